import numpy as np
import pytest

from segmentation import estimate_normals, knn


def _eigh_reference(xyz, nbr):
    normals, curvature = [], []
    for row in nbr:
        p = xyz[row[row >= 0]]
        c = np.cov(p.T, bias=True)
        w, v = np.linalg.eigh(c)
        w = np.clip(w, 0, None)
        normals.append(v[:, 0])
        curvature.append(w[0] / w.sum())
    return np.array(normals), np.array(curvature)


@pytest.mark.parametrize("kind", ["noisy_plane", "blob", "tilted_plane"])
def test_normals_match_numpy_eigh(kind):
    rng = np.random.default_rng(7)
    n = 400
    if kind == "blob":
        xyz = rng.normal(size=(n, 3)) * [1.0, 0.5, 0.2]
    else:
        xyz = np.c_[rng.random((n, 2)), rng.normal(0, 0.01, n)]
        if kind == "tilted_plane":
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            xyz = xyz @ q.T + [3.0, -2.0, 1.0]
    _, nbr = knn(xyz, 12)
    normals, curvature = estimate_normals(xyz, nbr)
    ref_n, ref_c = _eigh_reference(xyz.astype(np.float32).astype(np.float64), nbr)
    np.testing.assert_allclose(np.abs(np.sum(normals * ref_n, axis=1)), 1.0, atol=1e-4)
    np.testing.assert_allclose(curvature, ref_c, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)


def test_plane_line_and_coincident_points():
    g = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0)), -1).reshape(-1, 2)
    plane = np.c_[g, np.full(36, 2.0)]
    n, c = estimate_normals(plane, knn(plane, 9)[1])
    np.testing.assert_allclose(np.abs(n[:, 2]), 1.0, atol=1e-6)
    np.testing.assert_allclose(c, 0.0, atol=1e-6)

    line = np.c_[np.arange(10.0), np.arange(10.0), np.zeros(10)]
    n, c = estimate_normals(line, knn(line, 4)[1])
    np.testing.assert_allclose(n @ np.array([1, 1, 0]) / np.sqrt(2), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(c, 0.0, atol=1e-6)

    same = np.ones((5, 3))
    n, c = estimate_normals(same, knn(same, 3)[1])
    np.testing.assert_allclose(c, 1 / 3)
    np.testing.assert_allclose(n, np.tile([1.0, 0, 0], (5, 1)))


def test_missing_neighbours_are_skipped():
    xyz = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    nbr = np.array([[0, 1, 2, -1], [0, 1, 2, -1], [0, 1, 2, -1], [-1, -1, -1, -1]])
    n, c = estimate_normals(xyz, nbr)
    np.testing.assert_allclose(np.abs(n[:3, 2]), 1.0, atol=1e-6)
    assert c[3] == pytest.approx(1 / 3)  # no neighbourhood at all


def test_normals_errors():
    xyz = np.zeros((3, 3))
    with pytest.raises(ValueError, match=r"neighbors must have shape \(3, k\), got \(2, 2\)"):
        estimate_normals(xyz, np.zeros((2, 2), int))
    with pytest.raises(ValueError, match="must be an integer index array"):
        estimate_normals(xyz, np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"indices in \[0, 3\], expected \[-1, 2\]"):
        estimate_normals(xyz, np.array([[0, 3], [0, 1], [1, 2]]))
    with pytest.raises(TypeError, match="neighbors must be a numeric array"):
        estimate_normals(xyz, np.array([["a"], ["b"], ["c"]]))
