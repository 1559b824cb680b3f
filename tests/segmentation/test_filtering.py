import numpy as np
import pytest
from scipy.spatial.distance import cdist

from segmentation import auto_sparse_radius, sparse_filter
from segmentation.filtering import AUTO_RADIUS_FACTOR


def test_sparse_filter_hand_built_cloud():
    # a plus-shaped cluster of 5 points (centre + 4 at 0.1), a pair, and a lone point
    cluster = np.array([[0, 0, 0], [0.1, 0, 0], [-0.1, 0, 0], [0, 0.1, 0], [0, -0.1, 0]])
    pair = np.array([[5, 0, 0], [5.05, 0, 0]])
    lone = np.array([[9, 9, 9]])
    xyz = np.r_[cluster, pair, lone]
    # within 0.1 (inclusive): centre has 4, arms have 1 (the centre), pair members 1
    assert sparse_filter(xyz, 4, 0.1).tolist() == [True] + [False] * 7
    assert sparse_filter(xyz, 1, 0.1).tolist() == [True] * 7 + [False]
    # radius 0.15 gives the arms the centre and the two arms at 0.1 * sqrt(2)
    assert sparse_filter(xyz, 3, 0.15).tolist() == [True] * 5 + [False] * 3
    assert sparse_filter(xyz, 0, 0.01).all()
    assert not sparse_filter(xyz, 8, 100.0).any()  # 8 others needed, only 7 exist


def test_sparse_filter_matches_brute_force():
    rng = np.random.default_rng(11)
    xyz = rng.random((333, 3)) ** 2  # uneven density
    d = cdist(xyz, xyz)
    for k, r in [(1, 0.05), (5, 0.1), (12, 0.2)]:
        expected = ((d <= r).sum(axis=1) - 1) >= k
        np.testing.assert_array_equal(sparse_filter(xyz, k, r), expected)


def test_coincident_points_count_as_neighbours():
    xyz = np.zeros((4, 3))
    assert sparse_filter(xyz, 3, 0.0).all()


def test_auto_radius_is_factor_times_median_neighbour_distance():
    rng = np.random.default_rng(5)
    xyz = rng.random((500, 3))
    d = np.sort(cdist(xyz, xyz), axis=1)
    expected = AUTO_RADIUS_FACTOR * np.median(d[:, 4])
    assert auto_sparse_radius(xyz, 4) == pytest.approx(expected, rel=1e-5)
    assert auto_sparse_radius(xyz, 4, factor=1.0) == pytest.approx(
        expected / AUTO_RADIUS_FACTOR, rel=1e-5)


def test_auto_radius_keeps_a_surface_and_drops_strays():
    rng = np.random.default_rng(2)
    plane = np.c_[rng.random((3000, 2)), np.zeros(3000)]
    strays = rng.random((10, 3)) * 20 + [3.0, 3.0, 3.0]
    xyz = np.r_[plane, strays]
    keep = sparse_filter(xyz, 4, auto_sparse_radius(xyz, 4))
    assert keep[:3000].all() and not keep[3000:].any()


def test_filter_errors():
    xyz = np.zeros((3, 3))
    with pytest.raises(ValueError, match="min_neighbors == -1, must be >= 0"):
        sparse_filter(xyz, -1, 0.1)
    with pytest.raises(ValueError, match="radius == -0.1, must be >= 0.0"):
        sparse_filter(xyz, 1, -0.1)
    with pytest.raises(TypeError, match="radius must be an instance of float, not str"):
        sparse_filter(xyz, 1, "big")
    with pytest.raises(ValueError, match="min_neighbors=3 needs more than 3 points"):
        auto_sparse_radius(xyz, 3)
    with pytest.raises(ValueError, match="min_neighbors == 0, must be >= 1"):
        auto_sparse_radius(xyz, 0)
