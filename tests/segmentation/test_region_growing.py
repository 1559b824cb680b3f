import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from seg_scenes import grid_rect, make_room

from segmentation import (
    PRESETS,
    RegionGrowing,
    Segmentation,
    achievable_segmentation_accuracy,
    knn,
    region_growing,
    segment_adjacency,
)
from segmentation.filtering import AUTO_RADIUS_FACTOR


def same_partition(a, b):
    """Equal partitions up to renaming (-1 must match exactly)."""
    if not np.array_equal(a < 0, b < 0):
        return False
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    return len(np.unique(pairs[:, 0])) == len(pairs) == len(np.unique(pairs[:, 1]))


def perpendicular_planes(n=20, spacing=0.02):
    floor = grid_rect((0, 0, 0), (n * spacing, 0, 0), (0, n * spacing, 0), n, n)
    wall = grid_rect((0, 0, spacing), (n * spacing, 0, 0), (0, 0, n * spacing), n, n)
    return np.r_[floor, wall]


def test_two_perpendicular_planes_give_two_segments():
    xyz = perpendicular_planes()
    seg = RegionGrowing(use_color=False).segment(xyz)
    assert seg.n_segments == 2
    truth = np.repeat([0, 1], 400)
    assert same_partition(seg.point_segment, truth)
    assert seg.edges.tolist() == [[0, 1]] and seg.contact[0] > 0
    # unit mean normals along z and y
    np.testing.assert_allclose(np.abs(seg.normals[seg.point_segment[0]]), [0, 0, 1], atol=0.1)
    np.testing.assert_allclose(np.abs(seg.normals[seg.point_segment[-1]]), [0, 1, 0], atol=0.1)


def test_plane_with_two_colour_halves_splits_on_the_colour_boundary():
    xyz = grid_rect((0, 0, 0), (1.0, 0, 0), (0, 0.6, 0), 50, 30)
    half = (xyz[:, 0] > 0.5).astype(int)
    rgb = np.where(half[:, None] == 1, [200, 40, 40], [40, 40, 200]).astype(np.uint8)
    seg = RegionGrowing().segment(xyz, rgb)
    assert seg.n_segments == 2
    assert same_partition(seg.point_segment, half)
    np.testing.assert_allclose(seg.colors[seg.point_segment[half == 1][0]], [200, 40, 40])
    # without the colour test it is one plane
    assert RegionGrowing(use_color=False).segment(xyz, rgb).n_segments == 1


@pytest.mark.parametrize("seed", [0, 1])
def test_asa_is_one_on_a_piecewise_planar_coloured_room(seed):
    xyz, rgb, labels = make_room(20000, seed=seed)
    seg = RegionGrowing().segment(xyz, rgb)
    assert achievable_segmentation_accuracy(seg.point_segment, labels) == 1.0
    assert seg.n_segments < 0.01 * len(xyz)
    assert seg.assigned.all()


def test_statistics_and_graph_match_brute_force(room):
    xyz, rgb, _ = room
    est = RegionGrowing().fit(xyz, rgb)
    seg = est.segmentation_
    ps = seg.point_segment
    v = seg.n_segments
    # every kept point in exactly one segment; ids canonical (first appearance order)
    assert ps.min() == 0 and set(np.unique(ps)) == set(range(v))
    first = np.array([np.flatnonzero(ps == s)[0] for s in range(v)])
    assert (np.diff(first) > 0).all()
    np.testing.assert_array_equal(seg.sizes, np.bincount(ps, minlength=v))
    for s in range(v):
        np.testing.assert_allclose(seg.centroids[s], xyz[ps == s].mean(axis=0), atol=1e-9)
        np.testing.assert_allclose(seg.colors[s], rgb[ps == s].mean(axis=0), rtol=1e-5)
        n = est.normals_[ps == s]
        ref = n[np.argmin(est.curvature_[ps == s])]
        aligned = n * np.where(n @ ref < 0, -1, 1)[:, None]
        mean = aligned.sum(axis=0)
        np.testing.assert_allclose(seg.normals[s], mean / np.linalg.norm(mean), atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(seg.normals, axis=1), 1.0)
    # adjacency = brute-force k-NN contacts of the final labels, symmetric by construction
    _, nbr = knn(xyz, est.params_["k"])
    edges, contact = segment_adjacency(ps, nbr)
    np.testing.assert_array_equal(seg.edges, edges)
    np.testing.assert_array_equal(seg.contact, contact)
    assert (seg.edges[:, 0] < seg.edges[:, 1]).all()


def test_after_merging_small_segments_have_no_neighbour():
    rng = np.random.default_rng(4)
    xyz, rgb, _ = make_room(6000, seed=4, noise=0.01, color_noise=12)
    island = rng.normal(0, 0.01, (12, 3)) + [20.0, 20.0, 20.0]  # 12 points, far away
    xyz = np.r_[xyz, island]
    rgb = np.r_[rgb, np.full((12, 3), 128, np.uint8)]
    seg = RegionGrowing(k=8, sparse_k=0).segment(xyz, rgb)
    small = np.flatnonzero(seg.sizes < 30)
    assert np.isin(small, seg.edges).sum() == 0
    assert small.tolist() == [seg.point_segment[-1]]  # the island alone stays small


def test_output_is_deterministic(room):
    xyz, rgb, _ = room
    a = RegionGrowing().segment(xyz, rgb)
    b = RegionGrowing().segment(xyz.copy(), rgb.copy())
    for field in ("point_segment", "sizes", "centroids", "normals", "colors", "edges",
                  "contact"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


@settings(max_examples=6, deadline=None)
@given(shift=st.tuples(*[st.integers(-50, 50)] * 3), seed=st.integers(0, 100))
def test_translation_and_permutation_do_not_change_the_partition(shift, seed):
    # coordinates on a 2^-10 grid: translating by integers is exact in float32
    xyz, rgb, _ = make_room(3000, seed=seed, noise=0.003)
    xyz = np.round(xyz * 1024) / 1024
    base = RegionGrowing().segment(xyz, rgb).point_segment
    moved = RegionGrowing().segment(xyz + np.array(shift, float), rgb).point_segment
    np.testing.assert_array_equal(base, moved)  # canonical ids: equal arrays
    perm = np.random.default_rng(seed).permutation(len(xyz))
    shuffled = RegionGrowing().segment(xyz[perm], rgb[perm]).point_segment
    assert same_partition(shuffled, base[perm])


def test_sparse_filter_points_get_minus_one_and_nan_normals():
    xyz = perpendicular_planes()
    xyz = np.r_[xyz, [[9.0, 9.0, 9.0]]]
    est = RegionGrowing(use_color=False).fit(xyz)
    seg = est.segmentation_
    assert seg.point_segment[-1] == -1 and seg.assigned[:-1].all()
    assert np.isnan(est.normals_[-1]).all() and np.isnan(est.curvature_[-1])
    assert seg.sizes.sum() == len(xyz) - 1
    # 4th neighbour on a square grid: the 4 axis neighbours at the spacing
    assert est.params_["sparse_radius"] == pytest.approx(AUTO_RADIUS_FACTOR * 0.02, rel=1e-3)


def test_given_normals_are_used():
    xyz = grid_rect((0, 0, 0), (1.0, 0, 0), (0, 1.0, 0), 20, 20)
    normals = np.tile([0.0, 0.0, 1.0], (400, 1))
    normals[xyz[:, 0] > 0.5] = [1.0, 0.0, 0.0]  # pretend the right half is a wall
    est = RegionGrowing(use_color=False, min_size=0).fit(xyz, normals=normals * 3.0)
    assert est.segmentation_.n_segments == 2
    np.testing.assert_allclose(est.normals_, normals, atol=1e-6)


def test_timings_params_and_presets():
    xyz = perpendicular_planes()
    est = RegionGrowing(use_color=False, theta_deg=10.0).fit(xyz)
    assert list(est.timings_) == ["thinning", "neighbors", "filter", "normals", "growing",
                                  "merging", "graph", "total"]
    assert est.timings_["total"] == pytest.approx(sum(list(est.timings_.values())[:-1]))
    assert est.params_["theta_deg"] == 10.0 and est.params_["k"] == PRESETS["auto"]["k"]
    paper = PRESETS["paper"]
    assert (paper["theta_deg"], paper["color_threshold"], paper["min_size"],
            paper["sparse_k"], paper["sparse_radius"]) == (7.0, 30.0, 30, 40, 0.01)
    dense = perpendicular_planes(n=60, spacing=0.0015)  # ~44 points/cm^2, RGB-D-fusion-like
    est = RegionGrowing(preset="paper", use_color=False).fit(dense)
    assert est.params_["sparse_radius"] == 0.01
    assert est.segmentation_.assigned.mean() > 0.8
    assert "RegionGrowing(theta_deg=10.0, use_color=False)" == repr(
        RegionGrowing(theta_deg=10.0, use_color=False))


def test_functional_wrapper_equals_estimator(room):
    xyz, rgb, _ = room
    a = region_growing(xyz, rgb, theta_deg=9.0)
    b = RegionGrowing(theta_deg=9.0).segment(xyz, rgb)
    assert isinstance(a, Segmentation)
    np.testing.assert_array_equal(a.point_segment, b.point_segment)
    c = region_growing(xyz)  # no rgb: colours off
    assert c.colors is None


_PLANES = perpendicular_planes()  # 800 points, two perpendicular 20 x 20 grids
_BLACK = np.zeros_like(_PLANES)
_NAN = _PLANES.copy()
_NAN[3, 1] = np.nan

#: (estimator parameters, fit arguments, error type, message) of every bad input.
BAD_INPUTS = [
    ({}, (np.empty((0, 3)),), ValueError, "xyz has 0 points, need at least 1; the cloud is empty"),
    ({}, (_NAN, _BLACK), ValueError, "xyz has 1 points with NaN/inf coordinates"),
    ({}, (_PLANES,), ValueError, r"rgb is None but use_color=True.*use_color=False"),
    ({"use_color": False, "sparse_k": 0}, (_PLANES[:10],), ValueError,
     "k=15 neighbours requested but the cloud has only 10"),
    ({"preset": "paper", "use_color": False}, (_PLANES,), ValueError,
     r"only 0 of 800 points survive the sparse filter.*preset='auto'"),
    ({"use_color": False, "k": 3, "sparse_k": 10}, (_PLANES[:8],), ValueError,
     r"only 0 of 8 points survive the sparse filter \(points with fewer than sparse_k=10 "
     r"neighbours within the auto radius"),
    ({"preset": "pcl"}, (_PLANES, _BLACK), ValueError,
     r"unknown preset 'pcl'; choose one of 'paper', 'auto'"),
    ({"theta_deg": 120, "use_color": False}, (_PLANES,), ValueError,
     r"theta_deg == 120, must be <= 90.0"),
    ({"k": 2, "use_color": False}, (_PLANES,), ValueError, "k == 2, must be >= 3"),
    ({"min_size": True, "use_color": False}, (_PLANES,), TypeError,
     "min_size must be an instance of int, not bool"),
    ({"k": 15.0, "use_color": False}, (_PLANES,), TypeError,
     "k must be an instance of int, not float"),
    ({"merge_theta_deg": -1.0}, (_PLANES, _BLACK), ValueError,
     r"merge_theta_deg == -1.0, must be >= 0.0"),
    ({"sparse_radius": np.inf, "use_color": False}, (_PLANES,), ValueError,
     "sparse_radius == inf, must be a finite number"),
    ({"color_threshold": np.nan}, (_PLANES, _BLACK), ValueError,
     "color_threshold == nan, must be a finite number"),
    ({"use_color": "yes"}, (_PLANES, _BLACK), TypeError, "use_color must be True or False"),
    ({}, (_PLANES[:, :2],), ValueError, r"xyz must have shape \(n_points, 3\), got \(800, 2\)"),
    ({}, (np.full((3, 3), "a"),), TypeError, "xyz must be a numeric array"),
]


@pytest.mark.parametrize(("params", "args", "error", "match"), BAD_INPUTS)
def test_bad_input_raises_clear_errors(params, args, error, match):
    with pytest.raises(error, match=match):
        RegionGrowing(**params).fit(*args)


def test_functional_wrapper_rejects_unknown_parameters():
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) thetadeg; valid: k, theta_deg"):
        region_growing(_PLANES, thetadeg=5)


def test_bad_colours_and_normals():
    xyz = perpendicular_planes()
    est = RegionGrowing()
    with pytest.raises(ValueError, match="rgb has 5 rows but xyz has 800"):
        est.fit(xyz, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"rgb must lie in 0-255, got values in \[0, 300\]"):
        est.fit(xyz, np.r_[np.zeros((799, 3)), [[300, 0, 0]]])
    with pytest.raises(ValueError, match="rgb has NaN/inf values"):
        est.fit(xyz, np.full((800, 3), np.nan))
    with pytest.warns(UserWarning, match=r"rgb values all lie in \[0, 1\]"):
        est.fit(xyz, np.full((800, 3), 0.5))
    with pytest.raises(ValueError, match="normals has 800 zero-length rows"):
        est.fit(xyz, np.zeros((800, 3), np.uint8), normals=np.zeros((800, 3)))
    with pytest.raises(ValueError, match="normals has NaN/inf values"):
        est.fit(xyz, np.zeros((800, 3), np.uint8), normals=np.full((800, 3), np.inf))
