"""Normals and curvature from the covariance of each point's k-NN neighbourhood.

For point ``i`` with neighbourhood ``B_i`` (its k nearest neighbours, itself included),
``C_i = 1/k * sum_{p in B_i} (p - mean)(p - mean)^T`` has eigenvalues
``lambda0 <= lambda1 <= lambda2``; the normal is the eigenvector of ``lambda0`` and the
curvature (surface variation) is ``lambda0 / (lambda0 + lambda1 + lambda2)``, in
[0, 1/3]: 0 on a plane, 1/3 for an isotropic blob.

The kernel is one numba loop over points (O(n k), no (n, k, 3) gather):
covariance in float64 on centred coordinates, eigenvalues by the closed-form
trigonometric solution of the 3x3 symmetric problem, and the normal as the largest
cross product of two rows of ``C - lambda0 I``. It agrees with ``numpy.linalg.eigh``
to ~1e-6 on normals (tested) and is over ten times faster than gathering
(n, k, 3) neighbourhoods for ``einsum`` + batched ``eigh`` (0.08 s vs 1.0 s of CPU for
200k points, k=15).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from segmentation._validation import check_neighbors, check_points

__all__ = ["estimate_normals"]


def estimate_normals(xyz: np.ndarray, neighbors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and curvature of every point.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates.
    neighbors : ndarray of shape (n_points, k), integer
        Neighbourhood of each point, e.g. ``knn(xyz, k)[1]``; -1 entries are skipped.
        PCL's convention (and ours) includes the point itself.

    Returns
    -------
    normals : ndarray of shape (n_points, 3), float32
        Unit normals; the sign is arbitrary (normals are sign-ambiguous).
    curvature : ndarray of shape (n_points,), float32
        ``lambda0 / (lambda0 + lambda1 + lambda2)``. A neighbourhood of coincident
        points has no defined normal: curvature 1/3 (never a good seed), normal +x.

    Examples
    --------
    >>> import numpy as np
    >>> from segmentation import knn
    >>> g = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0)), -1).reshape(-1, 2)
    >>> xyz = np.c_[g, np.zeros(25)]
    >>> n, c = estimate_normals(xyz, knn(xyz, 8)[1])
    >>> bool(np.allclose(np.abs(n[:, 2]), 1) and np.allclose(c, 0))
    True
    """
    points = check_points(xyz)
    table = check_neighbors(neighbors, len(points))
    return _normals(points.astype(np.float32), table)


def _normals(points: np.ndarray, neighbors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # valid float32 (n, 3) points and int32 (n, k) neighbour table with entries in [-1, n)
    normals = np.empty((len(points), 3), np.float32)
    curvature = np.empty(len(points), np.float32)
    _normals_kernel(points, neighbors, normals, curvature)
    return normals, curvature


@numba.njit(cache=True, nogil=True)
def _normals_kernel(points, neighbors, normals, curvature):  # pragma: no cover - numba
    n, k = neighbors.shape
    for i in range(n):
        cnt = 0
        mx = my = mz = 0.0
        for j in range(k):
            q = neighbors[i, j]
            if q >= 0:
                mx += points[q, 0]
                my += points[q, 1]
                mz += points[q, 2]
                cnt += 1
        if cnt == 0:
            normals[i, 0], normals[i, 1], normals[i, 2] = 1.0, 0.0, 0.0
            curvature[i] = 1.0 / 3.0
            continue
        mx /= cnt
        my /= cnt
        mz /= cnt
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for j in range(k):
            q = neighbors[i, j]
            if q >= 0:
                dx = points[q, 0] - mx
                dy = points[q, 1] - my
                dz = points[q, 2] - mz
                a00 += dx * dx
                a01 += dx * dy
                a02 += dx * dz
                a11 += dy * dy
                a12 += dy * dz
                a22 += dz * dz
        l0, l1, l2, nx, ny, nz = _smallest_eigenpair(a00 / cnt, a01 / cnt, a02 / cnt,
                                                     a11 / cnt, a12 / cnt, a22 / cnt)
        normals[i, 0], normals[i, 1], normals[i, 2] = nx, ny, nz
        total = l0 + l1 + l2
        curvature[i] = l0 / total if total > 0 else 1.0 / 3.0


@numba.njit(cache=True, inline="always")
def _smallest_eigenpair(a00, a01, a02, a11, a12, a22):  # pragma: no cover - numba
    """Eigenvalues (ascending, clamped >= 0) and the unit eigenvector of the smallest."""
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0)
    if off <= 1e-30 * (a00 * a00 + a11 * a11 + a22 * a22) or p == 0.0:
        # (numerically) diagonal: eigenvalues are the diagonal, eigenvectors the axes
        if a00 <= a11 and a00 <= a22:
            return max(a00, 0.0), min(a11, a22), max(a11, a22), 1.0, 0.0, 0.0
        if a11 <= a22:
            return max(a11, 0.0), min(a00, a22), max(a00, a22), 0.0, 1.0, 0.0
        return max(a22, 0.0), min(a00, a11), max(a00, a11), 0.0, 0.0, 1.0
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02)) / (p * p * p)
    r = min(max(det / 2.0, -1.0), 1.0)
    phi = math.acos(r) / 3.0
    l2 = q + 2.0 * p * math.cos(phi)
    l0 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    l1 = 3.0 * q - l0 - l2
    # rows of A - l0 I; the normal is orthogonal to all of them
    r0x, r0y, r0z = a00 - l0, a01, a02
    r1x, r1y, r1z = a01, a11 - l0, a12
    r2x, r2y, r2z = a02, a12, a22 - l0
    c0x, c0y, c0z = r0y * r1z - r0z * r1y, r0z * r1x - r0x * r1z, r0x * r1y - r0y * r1x
    c1x, c1y, c1z = r0y * r2z - r0z * r2y, r0z * r2x - r0x * r2z, r0x * r2y - r0y * r2x
    c2x, c2y, c2z = r1y * r2z - r1z * r2y, r1z * r2x - r1x * r2z, r1x * r2y - r1y * r2x
    n0 = c0x * c0x + c0y * c0y + c0z * c0z
    n1 = c1x * c1x + c1y * c1y + c1z * c1z
    n2 = c2x * c2x + c2y * c2y + c2z * c2z
    rmax = max(r0x * r0x + r0y * r0y + r0z * r0z, r1x * r1x + r1y * r1y + r1z * r1z,
               r2x * r2x + r2y * r2y + r2z * r2z)
    if max(n0, n1, n2) <= 1e-20 * rmax * rmax:
        # lambda0 == lambda1 (collinear points): any unit vector orthogonal to the rows
        if r0x * r0x + r0y * r0y + r0z * r0z == rmax:
            ux, uy, uz = r0x, r0y, r0z
        elif r1x * r1x + r1y * r1y + r1z * r1z == rmax:
            ux, uy, uz = r1x, r1y, r1z
        else:
            ux, uy, uz = r2x, r2y, r2z
        if abs(ux) <= abs(uy) and abs(ux) <= abs(uz):  # cross with the least-aligned axis
            nx, ny, nz = 0.0, uz, -uy
        elif abs(uy) <= abs(uz):
            nx, ny, nz = -uz, 0.0, ux
        else:
            nx, ny, nz = uy, -ux, 0.0
        s = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx * s, ny * s, nz * s
    elif n0 >= n1 and n0 >= n2:
        s = 1.0 / math.sqrt(n0)
        nx, ny, nz = c0x * s, c0y * s, c0z * s
    elif n1 >= n2:
        s = 1.0 / math.sqrt(n1)
        nx, ny, nz = c1x * s, c1y * s, c1z * s
    else:
        s = 1.0 / math.sqrt(n2)
        nx, ny, nz = c2x * s, c2y * s, c2z * s
    return max(l0, 0.0), l1, l2, nx, ny, nz
