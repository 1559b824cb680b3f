"""Segment adjacency graph with contact counts, its contraction under merges, and
per-segment statistics.

Two segments are adjacent when some point of one lists a point of the other among its
k nearest neighbours. Their *contact* is the number of such k-NN links ``p -> q``
(``q`` among the k nearest of ``p``) between them, in either direction: a mutual pair
counts twice. Links are counted once each, so merging segments just adds contacts,
and the graph of the grown regions is built once and contracted through the merges
(:func:`_contract`) instead of being rebuilt from the points.
"""

from __future__ import annotations

import numba
import numpy as np

from segmentation._validation import check_labels, check_neighbors

__all__ = ["segment_adjacency"]


def segment_adjacency(point_segment: np.ndarray,
                      neighbors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Adjacency edges and contact counts of a per-point segmentation.

    Parameters
    ----------
    point_segment : ndarray of shape (n_points,), integer
        Segment id per point, -1 = unassigned (ignored).
    neighbors : ndarray of shape (n_points, k), integer
        k-NN table (e.g. ``knn(xyz, k)[1]``); -1 = no neighbour.

    Returns
    -------
    edges : ndarray of shape (n_edges, 2), int64
        Unique pairs ``i < j`` of adjacent segment ids, sorted lexicographically.
    contact : ndarray of shape (n_edges,), int64
        k-NN links between the two segments, either direction (mutual pairs twice).

    Examples
    --------
    >>> import numpy as np
    >>> seg = np.array([0, 0, 1, 1])
    >>> nbr = np.array([[1], [2], [1], [2]])
    >>> e, c = segment_adjacency(seg, nbr)
    >>> e.tolist(), c.tolist()  # links 1 -> 2 and 2 -> 1
    ([[0, 1]], [2])
    """
    labels = check_labels(point_segment, name="point_segment")
    table = check_neighbors(neighbors, len(labels))
    return _adjacency(labels, table)


def _adjacency(labels: np.ndarray, neighbors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # valid: int64 labels >= -1, int32 neighbour table in [-1, n)
    a, b = _cross_pairs(labels, neighbors)
    if len(a) == 0:
        return np.empty((0, 2), np.int64), np.empty(0, np.int64)
    width = np.int64(b.max()) + 1
    keys = a.astype(np.int64) * width + b
    del a, b
    keys.sort()  # unit weights: run lengths are the contacts, no argsort needed
    start = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    contact = np.diff(np.r_[start, len(keys)])
    keys = keys[start]
    return np.stack([keys // width, keys % width], axis=1), contact.astype(np.int64)


def _contract(edges: np.ndarray, contact: np.ndarray,
              mapping: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # mapping: old segment id -> new id; edges inside a new segment disappear
    width = np.int64(mapping.max()) + 1 if len(mapping) else np.int64(1)
    keys, weight = _mapped_keys(edges, contact, mapping, width)
    if len(keys) == 0:
        return np.empty((0, 2), np.int64), np.empty(0, np.int64)
    # sort-based: numba counting-sort assembly was 3x slower (scattered writes), and
    # numpy's hash-based unique ~50x slower on millions of keys
    order = np.argsort(keys)  # any order within equal keys: their weights are summed
    keys = keys[order]
    start = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    summed = np.add.reduceat(weight[order], start).astype(np.int64)
    keys = keys[start]
    return np.stack([keys // width, keys % width], axis=1), summed


@numba.njit(cache=True, nogil=True)
def _mapped_keys(edges, contact, mapping, width):  # pragma: no cover - numba
    """``lo * width + hi`` and the contact of every edge whose mapped ends differ."""
    keys = np.empty(len(edges), np.int64)
    weight = np.empty(len(edges), np.int64)
    m = 0
    for e in range(len(edges)):
        a, b = mapping[edges[e, 0]], mapping[edges[e, 1]]
        if a != b:
            keys[m] = min(a, b) * width + max(a, b)
            weight[m] = contact[e]
            m += 1
    return keys[:m], weight[:m]


def _unique_sorted(values: np.ndarray) -> np.ndarray:
    """Sorted distinct values (numpy's hash-based ``unique`` is ~50x slower on
    millions of integers)."""
    s = np.sort(values)
    return s[np.r_[True, s[1:] != s[:-1]]] if len(s) else s


@numba.njit(cache=True, nogil=True)
def _cross_pairs(labels, neighbors):  # pragma: no cover - numba
    """Segment pairs (a < b), int32, one per k-NN link i -> q joining two segments.

    Labels < 0 are skipped. Two passes (count, then fill) keep memory to the output.
    """
    n, k = neighbors.shape
    count = 0
    for i in range(n):
        li = labels[i]
        if li >= 0:
            for j in range(k):
                q = neighbors[i, j]
                if q >= 0 and labels[q] >= 0 and labels[q] != li:
                    count += 1
    a = np.empty(count, np.int32)
    b = np.empty(count, np.int32)
    m = 0
    for i in range(n):
        li = labels[i]
        if li >= 0:
            for j in range(k):
                q = neighbors[i, j]
                if q >= 0 and labels[q] >= 0 and labels[q] != li:
                    a[m], b[m] = min(li, labels[q]), max(li, labels[q])
                    m += 1
    return a, b


@numba.njit(cache=True, nogil=True)
def _first_seen_ids(labels, n_segments):  # pragma: no cover - numba
    """Renumber ids in order of first appearance (canonical ids); -1 stays -1."""
    new_id = np.full(n_segments, -1, np.int64)
    out = np.empty_like(labels)
    nxt = 0
    for i in range(len(labels)):
        v = labels[i]
        if v < 0:
            out[i] = -1
            continue
        if new_id[v] < 0:
            new_id[v] = nxt
            nxt += 1
        out[i] = new_id[v]
    return out


def _segment_statistics(labels: np.ndarray, n_segments: int, xyz: np.ndarray,
                        normals: np.ndarray, colors: np.ndarray | None,
                        order: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sizes (V,), centroids (V, 3), unit mean normals (V, 3), mean colours (V, 3) or None.

    Assumes validated input with every id in [0, n_segments) used (-1 ignored);
    ``order`` is the points by increasing curvature. Normals are sign-aligned to the
    normal of the segment's minimum-curvature point (its seed) before averaging; a mean
    that cancels to zero falls back to that seed normal.
    """
    palette = colors if colors is not None else np.zeros((1, 3), np.float32)
    sizes, xyz_sum, normal_sum, color_sum, reference = _segment_sums(
        labels, n_segments, xyz, normals, palette, colors is not None, order)
    length = np.linalg.norm(normal_sum, axis=1, keepdims=True)
    seed_normal = normals[reference].astype(np.float64)
    mean_normal = np.where(length > 0, normal_sum / np.where(length > 0, length, 1.0),
                           seed_normal)
    centroids = xyz_sum / sizes[:, None]
    mean_color = color_sum / sizes[:, None] if colors is not None else None
    return sizes, centroids, mean_normal, mean_color


@numba.njit(cache=True, nogil=True)
def _segment_sums(labels, n_segments, xyz, normals, colors, has_color,
                  order):  # pragma: no cover - numba
    """Per-segment sums; ``reference[v]`` = first point of segment v in ``order``."""
    reference = np.full(n_segments, -1, np.int64)
    for i in order:
        v = labels[i]
        if v >= 0 and reference[v] < 0:
            reference[v] = i
    sizes = np.zeros(n_segments, np.int64)
    xyz_sum = np.zeros((n_segments, 3))
    normal_sum = np.zeros((n_segments, 3))
    color_sum = np.zeros((n_segments, 3))
    for i in range(len(labels)):
        v = labels[i]
        if v < 0:
            continue
        sizes[v] += 1
        r = reference[v]
        dot = (normals[i, 0] * normals[r, 0] + normals[i, 1] * normals[r, 1]
               + normals[i, 2] * normals[r, 2])
        sign = -1.0 if dot < 0 else 1.0
        for c in range(3):
            xyz_sum[v, c] += xyz[i, c]
            normal_sum[v, c] += sign * normals[i, c]
            if has_color:
                color_sum[v, c] += colors[i, c]
    return sizes, xyz_sum, normal_sum, color_sum, reference
