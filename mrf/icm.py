"""Iterated conditional modes (Besag 1986), vectorised over independent node sets.

Sequential ICM moves one node at a time to its best label given its neighbours. Here
every round computes all nodes' best moves at once, then applies the moves of an
independent set: the improving nodes whose gain beats that of every improving
neighbour (ties broken by the lower index). No two chosen nodes are adjacent, so the
round is exactly a sequence of single-node ICM moves and the energy drops by the sum
of their gains. The fixed point is the same as sequential ICM's: no single node can
improve. ICM is a contrast baseline; expansion is much stronger.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from mrf.result import Move

logger = logging.getLogger(__name__)


def local_costs(unary: np.ndarray, tail: np.ndarray, head: np.ndarray, w: np.ndarray,
                labels: np.ndarray) -> np.ndarray:
    """Cost of every label at every node given its neighbours' labels, shape (V, C).

    ``cost[v, l] = U[v, l] + sum_{u ~ v} w_uv [y_u != l]``, with every undirected edge
    listed in both directions as ``tail -> head`` of weight ``w``. Inputs are assumed
    validated.
    """
    n, n_labels = unary.shape
    total = np.bincount(tail, weights=w, minlength=n)
    agree = np.bincount(tail * n_labels + labels[head], weights=w, minlength=n * n_labels)
    return unary + total[:, None] - agree.reshape(n, n_labels)


def icm_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray,
               current: float, max_cycles: int, callback: Callable[[Move], None] | None
               ) -> tuple[np.ndarray, list[float], bool]:
    """ICM rounds (one history entry per round) until no node can improve.

    ``callback`` is unused (ICM makes no graph-cut moves). Inputs are assumed validated.
    """
    n = unary.shape[0]
    rows = np.arange(n)
    tail = np.concatenate([edges[:, 0], edges[:, 1]])
    head = np.concatenate([edges[:, 1], edges[:, 0]])
    w = np.concatenate([weights, weights])
    history = [current]
    labels = labels.copy()
    for cycle in range(max_cycles + 1):
        cost = local_costs(unary, tail, head, w, labels)
        best = cost.argmin(axis=1)
        now = cost[rows, labels]
        gain = now - cost[rows, best]
        candidate = gain > 1e-9 * (1.0 + np.abs(now))
        if not candidate.any():
            return labels, history, True
        if cycle == max_cycles:
            break
        # a node is blocked by an improving neighbour with a larger gain (ties: lower index)
        beaten = candidate[head] & ((gain[head] > gain[tail])
                                    | ((gain[head] == gain[tail]) & (head < tail)))
        chosen = candidate.copy()
        chosen[tail[beaten]] = False
        labels[chosen] = best[chosen]
        current -= float(gain[chosen].sum())
        history.append(current)
        logger.debug("round %d: %d nodes moved, energy %.6f", cycle + 1,
                     int(chosen.sum()), current)
    return labels, history, False
