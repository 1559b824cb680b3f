import numpy as np
import pytest
from scipy.spatial import cKDTree

from segmentation import knn, spatial_order
from segmentation.neighbors import CHUNK_SIZE, _spread_bits


@pytest.mark.parametrize("n", [1, 2, 31, 33, 500])
def test_knn_matches_scipy(n):
    rng = np.random.default_rng(n)
    xyz = rng.random((n, 3))
    k = min(n, 7)
    dist, idx = knn(xyz, k)
    ref_d, ref_i = cKDTree(xyz).query(xyz, k=k)
    ref_d, ref_i = ref_d.reshape(n, k), ref_i.reshape(n, k)
    np.testing.assert_allclose(dist, ref_d, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(idx, ref_i)
    assert idx.dtype == np.int32 and dist.dtype == np.float32
    np.testing.assert_array_equal(idx[:, 0], np.arange(n))


def test_knn_without_self_and_radius():
    xyz = np.array([[0.0, 0, 0], [1, 0, 0], [2.5, 0, 0], [10, 0, 0]])
    dist, idx = knn(xyz, 2, radius=1.5, include_self=False)
    # neighbours within 1.5 (inclusive), others reported as -1 / inf
    assert idx.tolist() == [[1, -1], [0, 2], [1, -1], [-1, -1]]
    assert dist[0, 0] == pytest.approx(1.0) and np.isinf(dist[0, 1])
    d_exact, i_exact = knn(xyz, 1, radius=1.0, include_self=False)
    assert i_exact[:, 0].tolist() == [1, 0, -1, -1]  # distance exactly r counts


def test_knn_chunked_equals_whole(monkeypatch):
    rng = np.random.default_rng(3)
    xyz = rng.random((1000, 3))
    whole = knn(xyz, 5)
    monkeypatch.setattr("segmentation.neighbors.CHUNK_SIZE", 97)
    chunked = knn(xyz, 5)
    assert CHUNK_SIZE != 97
    np.testing.assert_array_equal(whole[1], chunked[1])
    np.testing.assert_array_equal(whole[0], chunked[0])


def test_knn_errors():
    xyz = np.zeros((4, 3))
    with pytest.raises(ValueError, match="k=5 neighbours requested but the cloud has only 4"):
        knn(xyz, 5)
    with pytest.raises(ValueError, match="besides self"):
        knn(xyz, 4, include_self=False)
    with pytest.raises(ValueError, match="k == 0, must be >= 1"):
        knn(xyz, 0)
    with pytest.raises(TypeError, match="k must be an instance of int, not float"):
        knn(xyz, 2.5)
    with pytest.raises(ValueError, match="radius must be a positive finite distance"):
        knn(xyz, 2, radius=-1)


def _morton_reference(q):
    code = 0
    for bit in range(21):
        for axis in range(3):
            code |= ((int(q[axis]) >> bit) & 1) << (3 * bit + axis)
    return code


def test_spread_bits_and_order_match_bitwise_reference():
    rng = np.random.default_rng(0)
    q = rng.integers(0, 2**21, (200, 3), dtype=np.uint64)
    spread = _spread_bits(q[:, 0])
    for value, got in zip(q[:, 0], spread, strict=True):
        assert int(got) == _morton_reference((value, 0, 0))
    # integer grid with extent 2**21 - 1 on the largest axis: quantisation is the identity
    q[0] = 0
    q[1] = 2**21 - 1
    order = spatial_order(q.astype(np.float64))
    codes = np.array([_morton_reference(row) for row in q])
    np.testing.assert_array_equal(order, np.argsort(codes, kind="stable"))


def test_spatial_order_is_a_stable_permutation():
    xyz = np.array([[1.0, 1, 1], [0, 0, 0], [1, 1, 1], [0, 0, 0]])
    assert spatial_order(xyz).tolist() == [1, 3, 0, 2]
    assert spatial_order(np.ones((3, 3))).tolist() == [0, 1, 2]  # zero extent


def test_self_comes_first_among_coincident_points():
    xyz = np.r_[np.zeros((6, 3)), np.eye(3)]
    _, idx = knn(xyz, 4)
    np.testing.assert_array_equal(idx[:, 0], np.arange(9))
    _, idx = knn(xyz, 3, include_self=False)
    assert not (idx == np.arange(9)[:, None]).any()
    assert set(idx[0]) <= {1, 2, 3, 4, 5}  # other copies, at distance 0
