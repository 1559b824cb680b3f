"""Region merging (step 4 of [DetSMRF]'s Algorithm 1), on the region adjacency graph.

1. *Colour merging*: adjacent regions whose mean colours (RGB 0-255, Euclidean) differ
   by less than a threshold are merged, transitively (connected components of the
   "similar colour" edges, like PCL's RegionGrowingRGB). Optionally only where their
   mean normals are also within an angle (``merge_theta_deg``), so that a white wall
   and a white ceiling stay apart.
2. *Small-region merging*: every region with fewer than ``min_size`` points is merged
   into its closest neighbouring region. Every neighbour touches it, so "closest" is
   read in appearance: the neighbour with the nearest mean colour when colours are
   used, else with the most similar orientation (mean of ``n n^T``, sign-free); then
   the one sharing the most k-NN links (largest contact), then the lower id.
   Small regions are mostly strips along creases, where k-NN normals tilt; their
   colour and their (still mostly one-sided) normals tell which side they came from,
   their contact does not. Rounds repeat on the contracted graph until every region
   has at least ``min_size`` points or no neighbour at all (an isolated island).

Both work on the graph only: per round a numba pass picks the neighbours, a numba
union-find joins them and the graph is contracted (one sort of the edge keys); the
points are relabelled once at the end.
"""

from __future__ import annotations

import logging

import numba
import numpy as np

from segmentation.graph import _contract

__all__: list[str] = []

logger = logging.getLogger(__name__)


def _components(n_nodes: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # node -> component id (ids ordered by their lowest node) for the edges a-b
    return _union_find(n_nodes, np.asarray(a, np.int64), np.asarray(b, np.int64))


@numba.njit(cache=True, nogil=True)
def _union_find(n_nodes, a, b):  # pragma: no cover - numba
    """Connected components; roots are the lowest node, ids follow the roots' order."""
    parent = np.arange(n_nodes)
    for e in range(len(a)):
        x, y = a[e], b[e]
        while parent[x] != x:  # find with path halving
            parent[x] = parent[parent[x]]
            x = parent[x]
        while parent[y] != y:
            parent[y] = parent[parent[y]]
            y = parent[y]
        if x < y:
            parent[y] = x
        elif y < x:
            parent[x] = y
    out = np.empty(n_nodes, np.int64)
    for v in range(n_nodes):  # parents have lower ids: one pass resolves the roots
        out[v] = v if parent[v] == v else out[parent[v]]
    ids = np.full(n_nodes, -1, np.int64)
    nxt = 0
    for v in range(n_nodes):
        r = out[v]
        if ids[r] < 0:
            ids[r] = nxt
            nxt += 1
        out[v] = ids[r]
    return out


def _merge_by_color(edges: np.ndarray, colors: np.ndarray, threshold: float,
                    normals: np.ndarray | None = None,
                    cos_theta: float | None = None) -> np.ndarray:
    """Mapping region -> merged region for colour merging.

    Assumes validated input: edges (E, 2) of region ids < len(colors), mean colours
    (V, 3), unit mean normals (V, 3) when ``cos_theta`` is given.
    """
    gate = cos_theta is not None
    similar = _similar(edges, colors, float(threshold) ** 2,
                       normals if gate else colors, gate, cos_theta if gate else 0.0)
    return _components(len(colors), edges[similar, 0], edges[similar, 1])


@numba.njit(cache=True, nogil=True)
def _similar(edges, colors, threshold2, normals, gate, cos_theta):  # pragma: no cover
    """Edges whose mean colours differ by less than the threshold (and, with ``gate``,
    whose mean normals are within the angle, sign ignored)."""
    out = np.empty(len(edges), np.bool_)
    for e in range(len(edges)):
        a, b = edges[e, 0], edges[e, 1]
        d2 = 0.0
        for c in range(3):
            d2 += (colors[a, c] - colors[b, c]) ** 2
        ok = d2 < threshold2
        if ok and gate:
            dot = 0.0
            for c in range(3):
                dot += normals[a, c] * normals[b, c]
            ok = abs(dot) > cos_theta
        out[e] = ok
    return out


def _merge_small(edges: np.ndarray, contact: np.ndarray, sizes: np.ndarray, min_size: int,
                 feature_sums: np.ndarray, euclidean: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mapping region -> merged region after small-region merging, and the
    contracted graph (edges, contact).

    ``feature_sums`` (V, d) are per-region sums of the appearance features: colours
    (``euclidean=True``: distance = Euclidean distance of the means), or the orientation
    tensors of :func:`_orientation_features` (``euclidean=False``: distance =
    1 - <mean_a, mean_b>). Assumes validated input: edges (E, 2) with i < j,
    contact (E,) > 0, sizes (V,) > 0.
    """
    mapping = np.arange(len(sizes), dtype=np.int64)
    rounds = 0
    while True:
        small = sizes < min_size
        source, target = _closest_neighbors(edges, contact, small, feature_sums / sizes[:, None],
                                            euclidean)
        if len(source) == 0:
            break
        step = _components(len(sizes), source, target)
        sizes = np.bincount(step, weights=sizes).astype(np.int64)
        feature_sums = np.stack([np.bincount(step, weights=feature_sums[:, c])
                                 for c in range(feature_sums.shape[1])], axis=1)
        edges, contact = _contract(edges, contact, step)
        mapping = step[mapping]
        rounds += 1
    logger.debug("small-region merging: %d rounds, %d regions", rounds, len(sizes))
    return mapping, edges, contact


@numba.njit(cache=True, nogil=True)
def _closest_neighbors(edges, contact, small, mean, euclidean):  # pragma: no cover
    """For every small region with a neighbour: (region, its closest neighbour).

    Closest = smallest appearance distance, then largest contact, then lowest id; one
    pass over the edges in both directions, no sort.
    """
    n = len(small)
    best = np.full(n, -1, np.int64)
    best_d = np.empty(n)
    best_w = np.empty(n, np.int64)
    d_feat = mean.shape[1]
    for e in range(len(edges)):
        for side in range(2):
            src, dst = edges[e, side], edges[e, 1 - side]
            if not small[src]:
                continue
            acc = 0.0
            for c in range(d_feat):
                if euclidean:
                    acc += (mean[src, c] - mean[dst, c]) ** 2
                else:
                    acc += mean[src, c] * mean[dst, c]
            dist = np.sqrt(acc) if euclidean else 1.0 - acc
            w = contact[e]
            b = best[src]
            if (b < 0 or dist < best_d[src] or (dist == best_d[src] and (
                    w > best_w[src] or (w == best_w[src] and dst < b)))):
                best[src], best_d[src], best_w[src] = dst, dist, w
    source = np.flatnonzero(best >= 0)
    return source, best[source]


def _orientation_features(normals: np.ndarray) -> np.ndarray:
    """Sign-free orientation features of unit normals, shape (n, 6).

    The entries of ``n n^T`` as ``[xx, yy, zz, r xy, r xz, r yz]`` with ``r = sqrt(2)``,
    so that the dot product of two rows is the Frobenius product of the tensors,
    ``<n_a, n_b>^2``; means of rows (regions) compare the same way, and sums add up
    under merging like colours do.
    """
    x, y, z = normals[:, 0].astype(np.float64), normals[:, 1], normals[:, 2]
    r = np.sqrt(2.0)
    return np.stack([x * x, y * y, z * z, r * x * y, r * x * z, r * y * z], axis=1)
