import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from segmentation.merging import _merge_by_color, _merge_small, _orientation_features


def test_colour_merging_is_transitive_and_optionally_gated_by_normals():
    # chain 0-1-2-3; colours 0, 8, 16, 60 with threshold 10 -> {0,1,2}, {3}
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    colors = np.array([[0, 0, 0], [8, 0, 0], [16, 0, 0], [60, 0, 0]], float)
    assert _merge_by_color(edges, colors, 10.0).tolist() == [0, 0, 0, 1]
    normals = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [1, 0, 0]], float)
    cos15 = np.cos(np.deg2rad(15))
    # 0-1 parallel (sign ignored), 1-2 perpendicular: the gate keeps 2 apart
    assert _merge_by_color(edges, colors, 10.0, normals, cos15).tolist() == [0, 0, 1, 2]
    assert _merge_by_color(edges, colors, 0.0).tolist() == [0, 1, 2, 3]


def test_small_region_goes_to_closest_colour_then_largest_contact():
    # region 1 (size 3) touches 0 (contact 9, far colour) and 2 (contact 1, near colour)
    edges = np.array([[0, 1], [1, 2]])
    contact = np.array([9, 1])
    sizes = np.array([50, 3, 40])
    means = np.array([[0, 0, 0], [100, 0, 0], [30, 0, 0]], float)
    mapping, e, c = _merge_small(edges, contact, sizes, 30, means * sizes[:, None], True)
    assert mapping.tolist() == [0, 1, 1] and e.tolist() == [[0, 1]] and c.tolist() == [9]
    # equal colours: the larger contact decides
    same = np.zeros((3, 3))
    mapping, _, _ = _merge_small(edges, contact, sizes, 30, same, True)
    assert mapping.tolist() == [0, 0, 1]


def test_without_colours_the_closest_orientation_wins():
    # region 1's normal is 30 deg from region 2's (sign flipped) and 60 deg from region 0's
    edges = np.array([[0, 1], [1, 2]])
    contact = np.array([9, 1])
    sizes = np.array([50, 3, 40])
    a = np.deg2rad([0.0, 60.0, 90.0])
    normals = np.c_[np.cos(a), np.sin(a), np.zeros(3)] * [[1], [1], [-1]]
    features = _orientation_features(normals)
    np.testing.assert_allclose(features @ features.T, (normals @ normals.T) ** 2, atol=1e-12)
    mapping, _, _ = _merge_small(edges, contact, sizes, 30, features * sizes[:, None], False)
    assert mapping.tolist() == [0, 1, 1]


def test_isolated_small_region_stays():
    mapping, e, c = _merge_small(np.empty((0, 2), np.int64), np.empty(0, np.int64),
                                 np.array([5, 100]), 30, np.zeros((2, 3)), True)
    assert mapping.tolist() == [0, 1] and len(e) == 0


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 40), density=st.floats(0.05, 0.6), q=st.integers(2, 60),
       seed=st.integers(0, 2**16), with_colour=st.booleans())
def test_after_merging_no_small_region_has_a_neighbour(n, density, q, seed, with_colour):
    rng = np.random.default_rng(seed)
    a, b = np.triu_indices(n, 1)
    pick = rng.random(len(a)) < density
    edges = np.stack([a[pick], b[pick]], axis=1)
    contact = rng.integers(1, 10, len(edges))
    sizes = rng.integers(1, 40, n)
    if with_colour:
        sums = rng.random((n, 3)) * 255 * sizes[:, None]
    else:
        normals = rng.normal(size=(n, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        sums = _orientation_features(normals) * sizes[:, None]
    mapping, e, c = _merge_small(edges, contact, sizes, q, sums, with_colour)
    merged_sizes = np.bincount(mapping, weights=sizes)
    has_neighbour = np.zeros(len(merged_sizes), bool)
    has_neighbour[e.ravel()] = True
    assert ((merged_sizes >= q) | ~has_neighbour).all()
    assert merged_sizes.sum() == sizes.sum()
    # every merge follows an edge: each merged group is connected by its internal edges
    inside = mapping[edges[:, 0]] == mapping[edges[:, 1]]
    graph = coo_matrix((np.ones(inside.sum()), (edges[inside, 0], edges[inside, 1])),
                       shape=(n, n))
    assert connected_components(graph, directed=False)[0] == len(merged_sizes)
    # contacts between groups are the sums of the original contacts
    assert c.sum() == contact[~inside].sum()
