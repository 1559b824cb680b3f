"""Binary graph cuts on PyMaxflow and the cycle loop shared by expansion and swap.

All functions here are private: the arrays they receive were validated by
:func:`mrf.solvers.solve`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import maxflow
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import reverse_cuthill_mckee

from mrf.result import Move

logger = logging.getLogger(__name__)

#: (unary, edges, weights, labels, energy, max_cycles, callback) -> (labels, history, converged)
CycleFn = Callable[..., tuple[np.ndarray, list[float], bool]]

#: A move proposes labels for (alpha, beta) and returns (labels, cut, constant).
MoveFn = Callable[[np.ndarray, int, int | None], tuple[np.ndarray, float, float]]


def binary_cut(cost0: np.ndarray, cost1: np.ndarray, i: np.ndarray, j: np.ndarray,
               cap: np.ndarray, rcap: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Minimise ``sum_v cost_{x_v}[v] + sum_e cap_e [x_i=0, x_j=1] + rcap_e [x_i=1, x_j=0]``.

    ``cap`` and ``rcap`` must be >= 0 (the energy is then submodular and max-flow is
    exact). Returns the minimiser ``x`` (bool, True = sink side = choice 1), the cut
    value of the graph and the constant such that ``cut + constant`` is the minimum.

    Node ``v`` gets a terminal edge of capacity ``max(d, 0)`` from the source and
    ``max(-d, 0)`` to the sink with ``d = cost1 - cost0``: choosing 1 (sink side) cuts the
    source edge, choosing 0 cuts the sink edge, so the cut is ``sum_v cost_x - cost0 -
    min(d, 0)`` plus the pairwise terms. Insertion is vectorised (``add_edges``,
    ``add_grid_tedges``) of whatever edges it is given (expansion's numba pass has
    already left out zero-capacity edges and forced nodes; swap passes its active set).
    ``i`` and ``j`` are fastest as int32 (PyMaxflow's node id type).
    """
    n = cost0.shape[0]
    graph = maxflow.Graph[float](n, i.shape[0])
    nodes = graph.add_nodes(n)
    graph.add_edges(i, j, cap, rcap)
    d = cost1 - cost0
    graph.add_grid_tedges(nodes, np.maximum(d, 0.0), np.maximum(-d, 0.0))
    cut = float(graph.maxflow())
    x = graph.get_grid_segments(nodes)
    constant = float(cost0.sum() + np.minimum(d, 0.0).sum())
    return x, cut, constant


def run_cycles(labels: np.ndarray, current: float, pairs: Sequence[tuple[int, int | None]],
               move: MoveFn, max_cycles: int, callback: Callable[[Move], None] | None
               ) -> tuple[np.ndarray, list[float], bool]:
    """Apply ``move`` to every (alpha, beta) of ``pairs`` per cycle until none improves.

    A proposal is accepted only when ``cut + constant`` is below the current energy by
    more than a relative ``1e-9`` (rounding in the float max-flow must not cause
    cycling). A move that failed is not tried again until another move has changed
    the labeling (it would fail again), which shortens the last, confirming cycle. Returns the labels, the energy history (initial, then per cycle) and
    whether the loop converged before ``max_cycles``.
    """
    history = [current]
    improved = False
    version = 0  # number of accepted moves so far
    failed_at: dict[tuple, int] = {}  # move -> version at which it last failed
    for cycle in range(max_cycles):
        improved = False
        for alpha, beta in pairs:
            if failed_at.get((alpha, beta)) == version:
                continue  # same labeling as when this move last failed: it fails again
            proposal, cut, constant = move(labels, alpha, beta)
            value = cut + constant
            if value < current - 1e-9 * (1.0 + abs(current)):
                labels, current, improved = proposal, value, True
                version += 1
                if callback is not None:
                    callback(Move(labels.copy(), alpha, beta, cut, constant))
            else:
                failed_at[alpha, beta] = version
        history.append(current)
        logger.debug("cycle %d: energy %.6f", cycle + 1, current)
        if not improved:
            break
    return labels, history, not improved


def locality_order(n_nodes: int, edges: np.ndarray) -> np.ndarray:
    """A node order with neighbours close together (reverse Cuthill-McKee).

    Max-flow walks the graph along its edges; with nodes numbered at random (as
    segment ids of a region-growing run are) most steps miss the CPU cache.
    Renumbering by RCM, once per solve, makes the moves about 1.5x faster on
    random geometric graphs. Returns ``perm`` with ``new node k = old node perm[k]``.
    """
    adjacency = coo_matrix((np.ones(edges.shape[0]), (edges[:, 0], edges[:, 1])),
                           shape=(n_nodes, n_nodes)).tocsr()
    return reverse_cuthill_mckee(adjacency + adjacency.T, symmetric_mode=True).astype(np.int64)


def reordered(cycles: CycleFn) -> CycleFn:
    """Wrap a cycle function to run on a :func:`locality_order` renumbering of the graph.

    Zero-weight edges (e.g. gated off by the normal test) never add energy and are
    dropped; the others are renumbered, sorted and handed over with their weights.
    Labels (also those in the callback's moves) are translated back, so callers see
    no difference.
    """

    def run(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray,
            current: float, max_cycles: int, callback: Callable[[Move], None] | None
            ) -> tuple[np.ndarray, list[float], bool]:
        edges, weights = edges[weights > 0], weights[weights > 0]
        perm = locality_order(unary.shape[0], edges)
        rank = np.empty_like(perm)
        rank[perm] = np.arange(perm.size)
        renumbered = np.sort(rank[edges], axis=1)
        order = np.lexsort((renumbered[:, 1], renumbered[:, 0]))
        report = None if callback is None else (
            lambda m: callback(m._replace(labels=m.labels[rank])))
        result, history, converged = cycles(unary[perm], renumbered[order], weights[order],
                                            labels[perm], current, max_cycles, report)
        return result[rank], history, converged

    return run
