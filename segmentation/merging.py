"""Region merging (step 4 of seed 001's Algorithm 1), on the region adjacency graph.

1. *Colour merging*: adjacent regions whose mean colours (RGB 0-255, Euclidean) differ
   by less than a threshold are merged, transitively (connected components of the
   "similar colour" edges, like PCL's RegionGrowingRGB). Optionally only where their
   mean normals are also within an angle (``merge_theta_deg``), so that a white wall
   and a white ceiling stay apart.
2. *Small-region merging*: every region with fewer than ``min_size`` points is merged
   into its closest neighbouring region. Every neighbour touches it, so "closest" is
   read in appearance: the neighbour with the nearest mean colour when colours are
   used, then the one sharing the most k-NN point pairs (largest contact), then the
   lower id. Small regions are mostly strips along creases, where k-NN normals tilt;
   their colour tells which side they came from, their contact does not. Rounds
   repeat on the contracted graph until every region has at least ``min_size``
   points or no neighbour at all (an isolated island).

Both work on the graph only (O(edges) per round, vectorised with numpy and
``scipy.sparse.csgraph``); the points are relabelled once at the end.
"""

from __future__ import annotations

import logging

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
    diff = np.linalg.norm(colors[edges[:, 0]] - colors[edges[:, 1]], axis=1)
    similar = diff < threshold
    if cos_theta is not None:
        dot = np.abs(np.einsum("ij,ij->i", normals[edges[:, 0]], normals[edges[:, 1]]))
        similar &= dot > cos_theta
    return _components(len(colors), edges[similar, 0], edges[similar, 1])


def _merge_small(edges: np.ndarray, contact: np.ndarray, sizes: np.ndarray, min_size: int,
                 color_sums: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mapping region -> merged region after small-region merging, and the
    contracted graph (edges, contact).

    Assumes validated input: edges (E, 2) with i < j, contact (E,) > 0, sizes (V,) > 0,
    and, to pick neighbours by colour, per-region colour sums (V, 3).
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
        if color_sums is None:
            distance = np.zeros(len(src))
        else:
            mean = color_sums / sizes[:, None]
            distance = np.linalg.norm(mean[src] - mean[dst], axis=1)
        # per source: closest colour, then largest contact, then lowest id
        order = np.lexsort((dst, -weight, distance, src))
        first = np.ones(len(order), bool)
        first[1:] = src[order[1:]] != src[order[:-1]]
        best = order[first]
        step = _components(len(sizes), src[best], dst[best])
        sizes = np.bincount(step, weights=sizes).astype(np.int64)
        if color_sums is not None:
            color_sums = np.stack([np.bincount(step, weights=color_sums[:, c])
                                   for c in range(3)], axis=1)
        edges, contact = _contract(edges, contact, step)
        mapping = step[mapping]
        rounds += 1
    logger.debug("small-region merging: %d rounds, %d regions", rounds, len(sizes))
    return mapping, edges, contact
