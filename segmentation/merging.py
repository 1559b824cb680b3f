"""Region merging (step 4 of seed 001's Algorithm 1), on the region adjacency graph.

1. *Colour merging*: adjacent regions whose mean colours (RGB 0-255, Euclidean) differ
   by less than a threshold are merged, transitively (connected components of the
   "similar colour" edges, like PCL's RegionGrowingRGB). Optionally only where their
   mean normals are also within an angle (``merge_theta_deg``), so that a white wall
   and a white ceiling stay apart.
2. *Small-region merging*: every region with fewer than ``min_size`` points is merged
   into its closest neighbouring region. Every neighbour touches it, so "closest" is
   read in appearance: the neighbour with the nearest mean colour when colours are
   used, else with the most similar orientation (mean of ``n n^T``, sign-free); then
   the one sharing the most k-NN point pairs (largest contact), then the lower id.
   Small regions are mostly strips along creases, where k-NN normals tilt; their
   colour and their (still mostly one-sided) normals tell which side they came from,
   their contact does not. Rounds repeat on the contracted graph until every region
   has at least ``min_size`` points or no neighbour at all (an isolated island).

Both work on the graph only (O(edges) per round, vectorised with numpy and
``scipy.sparse.csgraph``); the points are relabelled once at the end.
"""

from __future__ import annotations

import logging

import numba
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from segmentation.graph import _contract

__all__: list[str] = []

logger = logging.getLogger(__name__)


def _components(n_nodes: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # node -> component id (ids ordered by their lowest node) for the edges a-b
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n_nodes, n_nodes))
    return connected_components(graph, directed=False)[1].astype(np.int64)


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


@numba.njit(cache=True)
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
        # every edge in both directions: (small region, neighbour, contact)
        src = np.concatenate([edges[:, 0], edges[:, 1]])
        dst = np.concatenate([edges[:, 1], edges[:, 0]])
        weight = np.concatenate([contact, contact])
        pick = small[src]
        if not pick.any():
            break
        src, dst, weight = src[pick], dst[pick], weight[pick]
        mean = feature_sums / sizes[:, None]
        if euclidean:
            distance = np.linalg.norm(mean[src] - mean[dst], axis=1)
        else:
            distance = 1.0 - np.einsum("ij,ij->i", mean[src], mean[dst])
        # per source: closest appearance, then largest contact, then lowest id
        order = np.lexsort((dst, -weight, distance, src))
        first = np.ones(len(order), bool)
        first[1:] = src[order[1:]] != src[order[:-1]]
        best = order[first]
        step = _components(len(sizes), src[best], dst[best])
        sizes = np.bincount(step, weights=sizes).astype(np.int64)
        feature_sums = np.stack([np.bincount(step, weights=feature_sums[:, c])
                                 for c in range(feature_sums.shape[1])], axis=1)
        edges, contact = _contract(edges, contact, step)
        mapping = step[mapping]
        rounds += 1
    logger.debug("small-region merging: %d rounds, %d regions", rounds, len(sizes))
    return mapping, edges, contact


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
