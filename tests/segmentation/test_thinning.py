"""Voxel-grid thinning: cells, representatives, the auto cell size, and segmentation
through it."""

import numpy as np
import pytest

from segmentation import (
    RegionGrowing,
    achievable_segmentation_accuracy,
    auto_voxel_size,
    thin_to,
    voxel_thin,
)
from tests.segmentation.seg_scenes import grid_rect, make_room


def test_cells_means_and_counts_by_hand():
    xyz = np.array([[0.0, 0.0, 0.0], [0.009, 0.001, 0.0], [0.0, 0.0, 0.015],
                    [0.021, 0.0, 0.0], [0.02, 0.0, 0.001]])
    rgb = np.array([[0, 0, 0], [100, 50, 10], [7, 7, 7], [10, 20, 30], [30, 20, 10]])
    cell, centre, colour, size = voxel_thin(xyz, 0.01, rgb)
    # keys in (x, y, z) order: (0,0,0), (0,0,1), (2,0,0)
    assert cell.tolist() == [0, 0, 1, 2, 2] and cell.dtype == np.int64
    assert size.tolist() == [2, 1, 2]
    np.testing.assert_allclose(centre, [[0.0045, 0.0005, 0.0], [0.0, 0.0, 0.015],
                                        [0.0205, 0.0, 0.0005]])
    np.testing.assert_allclose(colour, [[50, 25, 5], [7, 7, 7], [20, 20, 20]])
    assert voxel_thin(xyz, 0.01)[2] is None


@pytest.mark.parametrize("size", [0.0, -0.01, float("nan")])
def test_bad_voxel_size(size):
    with pytest.raises(ValueError, match="voxel_size must be > 0"):
        voxel_thin(np.zeros((3, 3)), size)


def test_too_fine_grid_is_refused():
    xyz = np.array([[0.0, 0.0, 0.0], [1000.0, 1000.0, 1000.0]])
    with pytest.raises(ValueError, match="too small for a cloud of this extent"):
        voxel_thin(xyz, 1e-6)


@pytest.mark.parametrize("regular", [True, False])
def test_auto_size_brings_the_cloud_near_the_cap(regular):
    if regular:
        plane = grid_rect((0, 0, 0), (1, 0, 0), (0, 1, 0), 400, 400)  # 2.5 mm apart
    else:
        plane = np.c_[np.random.default_rng(0).random((160_000, 2)), np.zeros(160_000)]
    assert auto_voxel_size(plane) == 0.0  # 160k points: under the default cap
    size = auto_voxel_size(plane, max_points=40_000)
    assert size == pytest.approx(0.005, rel=0.15)  # 1 m^2 in 40k cells of 5 mm
    assert voxel_thin(plane, size)[0].max() + 1 == pytest.approx(40_000, rel=0.3)
    assert auto_voxel_size(plane, max_points=40_000) == size  # deterministic


def test_auto_size_on_a_room():
    xyz, _, _ = make_room(60000, seed=2)
    size = auto_voxel_size(xyz, max_points=15_000)
    assert voxel_thin(xyz, size)[0].max() + 1 == pytest.approx(15_000, rel=0.3)


def _two_planes(n_side):
    # the wall stands 8 cm behind the floor's edge: no grid cell holds both planes and no
    # 15-cell neighbourhood reaches across (cells that straddle a crease average it into
    # a bevel, a strip of its own on clean planes; the room test has real creases)
    floor = grid_rect((0, 0, 0), (1, 0, 0), (0, 1, 0), n_side, n_side)
    wall = grid_rect((0, -0.08, 0), (1, 0, 0), (0, 0, 1), n_side, n_side)
    return np.r_[floor, wall], np.repeat([0, 1], n_side * n_side)


def test_perpendicular_planes_through_a_grid():
    xyz, truth = _two_planes(120)  # 8.3 mm apart, 2 cm cells
    est = RegionGrowing(use_color=False, voxel_size=0.02).fit(xyz)
    seg = est.segmentation_
    assert seg.n_segments == 2
    assert (seg.point_segment >= 0).all()
    assert seg.sizes.sum() == len(xyz)  # sizes count points, not cells
    assert achievable_segmentation_accuracy(seg.point_segment, truth) > 0.99
    np.testing.assert_allclose(np.sort(np.abs(seg.normals), axis=0)[:, 2], [0, 1], atol=0.05)
    assert est.normals_.shape == (len(xyz), 3) and est.curvature_.shape == (len(xyz),)
    assert est.params_["voxel_size"] == 0.02
    assert "thinning" in est.timings_ and est.timings_["thinning"] >= 0


def test_given_normals_follow_the_cells():
    xyz, truth = _two_planes(60)
    normals = np.where(truth[:, None] == 0, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    est = RegionGrowing(use_color=False, voxel_size=0.05).fit(xyz, normals=normals)
    assert est.segmentation_.n_segments == 2
    assigned = est.segmentation_.point_segment >= 0
    # a cell takes its first point's normal: cells on the crease may take the other plane's
    agree = (np.abs(est.normals_[assigned] * normals[assigned]).sum(axis=1) > 0.99).mean()
    assert agree > 0.95


def test_thinned_room_keeps_its_elements():
    xyz, rgb, labels = make_room(30000, seed=1)
    plain = RegionGrowing().fit(xyz, rgb)
    thinned = RegionGrowing(voxel_size=0.06).fit(xyz, rgb)
    assert plain.params_["voxel_size"] == 0.0  # auto: small clouds are not thinned
    seg = thinned.segmentation_
    assert achievable_segmentation_accuracy(seg.point_segment, labels) > 0.98
    assert seg.sizes.sum() == (seg.point_segment >= 0).sum()
    colours = rgb[seg.point_segment == 0].mean(axis=0)
    np.testing.assert_allclose(seg.colors[0], colours, rtol=1e-6)


def test_thin_to_widens_the_cell_on_thick_surfaces():
    # a 1 m^2 plane with +-4 mm of noise, 160k points, 40k cells wanted: the area estimate
    # alone leaves too many (the noise spreads points over two layers of 6 mm cells); one
    # widening fixes it
    rng = np.random.default_rng(3)
    plane = np.c_[rng.random((160_000, 2)), rng.uniform(-0.004, 0.004, 160_000)]
    first = voxel_thin(plane, auto_voxel_size(plane, max_points=40_000))[0].max() + 1
    assert first > 1.2 * 40_000
    size, (cell, centre, colour, count) = thin_to(plane, max_points=40_000)
    assert size > auto_voxel_size(plane, max_points=40_000)
    assert 0.8 * 40_000 <= len(centre) <= 1.2 * 40_000 and count.sum() == 160_000 and colour is None
    np.testing.assert_array_equal(cell, voxel_thin(plane, size)[0])
    assert thin_to(plane[:1000], max_points=40_000) == (0.0, None)
