"""Alpha-beta swap for Potts energies with per-edge weights (Boykov, Veksler, Zabih 2001).

A swap move lets the nodes labelled ``alpha`` or ``beta`` exchange these two labels
(``x_v = 1`` means ``beta``). Edges inside the active set become symmetric graph edges
of capacity ``w``; an edge from an active node to a node of a third label costs ``w``
whatever the choice, so it and everything outside the active set go into the constant.
Unlike expansion, swap has no constant-factor guarantee, but it handles semi-metrics.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import combinations

import numpy as np

from mrf._graphcut import binary_cut, run_cycles
from mrf.result import Move


def swap_move(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray,
              alpha: int, beta: int) -> tuple[np.ndarray, float, float]:
    """Best alpha-beta swap of ``labels``: ``(new_labels, cut, constant)``.

    ``energy(new_labels) == cut + constant`` (up to rounding). Inputs are assumed validated.
    """
    active = (labels == alpha) | (labels == beta)
    nodes = np.flatnonzero(active)
    local = np.full(labels.shape[0], -1, dtype=np.int64)
    local[nodes] = np.arange(nodes.size)
    inside = active[edges[:, 0]] & active[edges[:, 1]]
    outside_unary = unary[np.arange(labels.shape[0]), labels][~active].sum()
    cut_edges = labels[edges[:, 0]] != labels[edges[:, 1]]
    outside_pairwise = weights[~inside & cut_edges].sum()
    if nodes.size == 0:  # neither label present: the move changes nothing
        return labels, 0.0, float(outside_unary + outside_pairwise)
    w = weights[inside]
    x, cut, constant = binary_cut(unary[nodes, alpha], unary[nodes, beta],
                                  local[edges[inside, 0]], local[edges[inside, 1]], w, w)
    proposal = labels.copy()
    proposal[nodes] = np.where(x, beta, alpha)
    return proposal, cut, constant + float(outside_unary + outside_pairwise)


def swap_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray,
                labels: np.ndarray, current: float, max_cycles: int,
                callback: Callable[[Move], None] | None
                ) -> tuple[np.ndarray, list[float], bool]:
    """Swap cycles over all label pairs ``alpha < beta`` until no swap lowers the energy."""
    pairs = list(combinations(range(unary.shape[1]), 2))
    return run_cycles(labels, current, pairs,
                      lambda y, alpha, beta: swap_move(unary, edges, weights, y, alpha, beta),
                      max_cycles, callback)
