"""Neighbourhoods: k nearest neighbours (optionally within a radius) and spatial ordering.

The KD-tree is pykdtree's (float32, OpenMP-parallel queries, uint32 indices). Queries
run in chunks so that a 4-million-point cloud never holds more than one chunk of
float64/uint32 scratch beyond the int32 result. Sorting a cloud along a Morton
(Z-order) curve first makes the tree queries, the covariance gather and the region
growing cache-friendly, which roughly halves the neighbour-search time on scans whose
points arrive in scanner order.
"""

from __future__ import annotations

import logging

import numpy as np
from pykdtree.kdtree import KDTree

from segmentation._validation import check_int, check_points

__all__ = ["knn", "spatial_order"]

logger = logging.getLogger(__name__)

#: Points per query chunk: bounds scratch memory to chunk * k * 8 bytes.
CHUNK_SIZE = 1 << 18

#: Radii are widened by this relative amount so that "within r" is inclusive despite
#: pykdtree's strict test on float32 squared distances.
_INCLUSIVE = 1.0 + 2.0**-20


def knn(xyz: np.ndarray, k: int, *, radius: float | None = None,
        include_self: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """k nearest neighbours of every point of a cloud.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates.
    k : int
        Neighbours per point; at most ``n_points`` (``n_points - 1`` without self).
    radius : float, optional
        Only neighbours within this distance (inclusive); the others are reported
        as index -1 and distance inf. Default: no limit.
    include_self : bool, default=True
        Whether each point counts as its own first neighbour (PCL's convention for
        normal estimation). With coincident points "self" is one of the copies.

    Returns
    -------
    distances : ndarray of shape (n_points, k), float32
        Sorted ascending.
    indices : ndarray of shape (n_points, k), int32
        Neighbour indices, -1 where none lies within ``radius``.

    Raises
    ------
    ValueError
        Bad coordinates, or ``k`` outside [1, n_points] (``n_points - 1`` without self).

    Examples
    --------
    >>> import numpy as np
    >>> d, i = knn(np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]]), 2)
    >>> i.tolist()
    [[0, 1], [1, 0], [2, 1]]
    """
    points = check_points(xyz)
    extra = 0 if include_self else 1
    k = check_int(k, "k", 1)
    if k + extra > len(points):
        raise ValueError(
            f"k={k} neighbours{'' if include_self else ' besides self'} requested but the "
            f"cloud has only {len(points)} points; lower k"
        )
    if radius is not None:
        radius = float(radius)
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be a positive finite distance, got {radius}")
    pts32 = points.astype(np.float32)
    dist, idx = _query(KDTree(pts32), pts32, k + extra, radius)
    return dist[:, extra:], idx[:, extra:]


def _query(tree: KDTree, queries: np.ndarray, k: int,
           radius: float | None) -> tuple[np.ndarray, np.ndarray]:
    # valid inputs: float32 (m, 3) queries, 1 <= k <= tree size
    m = len(queries)
    dist = np.empty((m, k), np.float32)
    idx = np.empty((m, k), np.int32)
    bound = None if radius is None else radius * _INCLUSIVE
    for start in range(0, m, CHUNK_SIZE):
        stop = min(start + CHUNK_SIZE, m)
        d, i = tree.query(queries[start:stop], k=k, distance_upper_bound=bound)
        d = d.reshape(stop - start, k)
        i = i.reshape(stop - start, k).astype(np.int32)
        i[~np.isfinite(d)] = -1
        dist[start:stop], idx[start:stop] = d, i
    return dist, idx


def spatial_order(xyz: np.ndarray) -> np.ndarray:
    """Permutation that sorts points along a Morton (Z-order) curve.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates.

    Returns
    -------
    ndarray of shape (n_points,), int64
        ``xyz[order]`` is spatially coherent; ties keep input order (stable sort).
    """
    return _morton_order(check_points(xyz))


def _morton_order(points: np.ndarray) -> np.ndarray:
    # valid finite (n, 3) float64; 21 bits per axis on one isotropic scale
    lo = points.min(axis=0)
    extent = float((points.max(axis=0) - lo).max())
    scale = (2**21 - 1) / extent if extent > 0 else 0.0
    q = ((points - lo) * scale).astype(np.uint64)
    code = _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << 1) | (_spread_bits(q[:, 2]) << 2)
    return np.argsort(code, kind="stable")


def _spread_bits(v: np.ndarray) -> np.ndarray:
    # insert two zero bits between each of the low 21 bits (magic-number bit interleave)
    v = v & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v
