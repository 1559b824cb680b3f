"""Neighbourhoods: exact k nearest neighbours, and spatial ordering.

The KD-tree is pykdtree's (float32, OpenMP-parallel queries, uint32 indices); queries
run in chunks so that a 4-million-point cloud holds one chunk of scratch beyond the
int32 result. Sorting a cloud along a Morton (Z-order) curve first
(:func:`spatial_order`) makes the queries, the covariance gather and the region growing
cache-friendly: on scanner-ordered points it roughly halves the query time.

(Two alternatives were tried and dropped, both slower than one tree on Morton-ordered
points: a uniform-grid k-NN in numba -- scanned rooms vary ~50x in density between
near and far surfaces, so any one cell size is wrong somewhere -- and per-tile trees
with halos, whose margins the sparse far surfaces make wide.)
"""

from __future__ import annotations

import logging
import numbers

import numpy as np
from pykdtree.kdtree import KDTree

from estimator_base import check_param
from segmentation._validation import check_points

__all__ = ["knn", "spatial_order"]

logger = logging.getLogger(__name__)

#: Points per KD-tree query chunk: bounds scratch memory to chunk * k * 8 bytes.
CHUNK_SIZE = 1 << 18

#: KD-tree leaf size (pykdtree's default is 16; 32 queries ~7 % faster here).
LEAF_SIZE = 32

#: Radii are widened by this relative amount so that "within r" is inclusive despite
#: float32 rounding and pykdtree's strict test.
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
        Whether each point is its own first neighbour (PCL's convention for normal
        estimation); it is, in column 0, even among coincident points.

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
    k = check_param(k, "k", numbers.Integral, min_val=1)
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
    dist, idx = _knn_table(pts32, k + extra, _build_tree(pts32))
    dist, idx = dist[:, extra:], idx[:, extra:]
    if radius is not None:
        far = dist > radius * _INCLUSIVE
        dist[far], idx[far] = np.inf, -1
    return dist, idx


def _build_tree(points: np.ndarray) -> KDTree:
    """KD-tree on float32 (n, 3) points."""
    return KDTree(points, leafsize=LEAF_SIZE)


def _knn_table(points: np.ndarray, k: int, tree: KDTree,
               dist_column: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Exact k-NN (self in column 0) of float32 ``points``; ``tree`` is built on them.

    Returns distances (n, k) float32 -- or only column ``dist_column``, shape (n,) --
    and int32 indices (n, k). Assumes valid input with 1 <= k <= n; fastest when the
    points are in Morton order (:func:`_morton_order`).
    """
    n = len(points)
    dist = np.empty((n, k) if dist_column is None else n, np.float32)
    idx = np.empty((n, k), np.int32)
    for start in range(0, n, CHUNK_SIZE):
        stop = min(start + CHUNK_SIZE, n)
        d, i = _query(tree, points[start:stop], k)
        _self_first(i, d, np.arange(start, stop))
        idx[start:stop] = i
        dist[start:stop] = d if dist_column is None else d[:, dist_column]
    return dist, idx


def _self_first(idx: np.ndarray, dist: np.ndarray, rows: np.ndarray) -> None:
    # put each point itself in column 0: among coincident copies it may come later, or,
    # with more than k copies, not at all (then it replaces the copy in column 0)
    bad = np.flatnonzero(idx[:, 0] != rows)
    if len(bad) == 0:
        return
    hit = idx[bad] == rows[bad, None]
    where = np.where(hit.any(axis=1), hit.argmax(axis=1), 0)
    idx[bad, where] = idx[bad, 0]
    idx[bad, 0] = rows[bad]
    dist[bad, where] = dist[bad, 0]
    dist[bad, 0] = 0.0


def _query(tree: KDTree, queries: np.ndarray, k: int, radius: float | None = None,
           mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """KD-tree k-NN of float32 ``queries`` in chunks; -1 / inf beyond ``radius``.

    ``mask`` (n_tree,) bool marks tree points that must not be returned. Assumes valid
    input with 1 <= k <= number of unmasked tree points.
    """
    m = len(queries)
    dist = np.empty((m, k), np.float32)
    idx = np.empty((m, k), np.int32)
    bound = None if radius is None else radius * _INCLUSIVE
    for start in range(0, m, CHUNK_SIZE):
        stop = min(start + CHUNK_SIZE, m)
        d, i = tree.query(queries[start:stop], k=k, distance_upper_bound=bound, mask=mask)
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
