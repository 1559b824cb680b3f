"""Alpha-expansion for Potts energies with per-edge weights (Boykov, Veksler, Zabih 2001).

An alpha-expansion move lets every node either keep its label or switch to ``alpha``.
With ``x_v = 1`` meaning "switch", the move energy is a submodular binary energy,
minimised exactly by one max-flow. For an edge (i, j) of weight ``w`` and current labels
``(a, b)`` the pairwise table is ``A = E(0,0) = w[a != b]``, ``B = E(0,1) = w[a != alpha]``,
``C = E(1,0) = w[alpha != b]``, ``D = E(1,1) = 0``; it is written as
``A + (C - A) x_i - C x_j + (B + C - A) (1 - x_i) x_j`` where ``B + C - A >= 0`` is the
triangle inequality of the Potts metric. The linear parts go into the terminal edges,
``B + C - A`` into a directed edge i -> j.

Before the max-flow, nodes whose choice is forced are taken out of the graph (exactly:
every minimiser agrees on them):

- nodes labelled ``alpha`` already (both choices give the same labeling);
- nodes whose data preference outweighs every pairwise term they touch: keeping costs
  ``d = cost1 - cost0`` less than switching, and switching can save at most the sum
  ``out`` of the capacities of its outgoing edges, so ``d > out`` forces ``x_v = 0``;
  likewise ``-d > in`` (the incoming capacities) forces ``x_v = 1``.

Their edges become data terms of the free end or constants. On segment-like graphs this
removes about a quarter of the nodes and 40 % of the edges, which is where max-flow spends
its time. One numba pass builds the reduced graph into buffers reused across moves
(fresh large numpy temporaries per move cost as much as the max-flow at 10k nodes).

Expansion's local minimum is within a factor 2 of the global optimum for Potts
(Boykov et al., Theorem 6.1).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

from mrf._graphcut import binary_cut, run_cycles
from mrf.result import Move


@numba.njit(cache=True)
def _reduced_move_graph(labels, alpha, cost0, cost_alpha, i, j, weights,
                        c0, c1, cap, out_cap, in_cap, state, local, ei, ej, ecap
                        ):  # pragma: no cover - numba
    """Fill the buffers with the move's reduced graph; return (n_free, n_edges, constant).

    On return ``state[v]`` is 0 (keeps), 1 (switches) or -1 (free: node ``local[v]`` of
    the reduced graph), ``c0[:n_free]`` / ``c1[:n_free]`` are the free nodes' data costs
    and ``ei, ej, ecap[:n_edges]`` the reduced edges; the move energy of any ``x`` that
    agrees with the forced nodes is ``constant`` plus the reduced graph's energy.
    """
    n, m = labels.shape[0], i.shape[0]
    for v in range(n):
        c0[v] = cost0[v]
        c1[v] = cost_alpha[v]
        out_cap[v] = 0.0
        in_cap[v] = 0.0
    constant = 0.0
    for e in range(m):
        a, b, w = labels[i[e]], labels[j[e]], weights[e]
        term_a = w if a != b else 0.0
        term_b = w if a != alpha else 0.0
        term_c = w if b != alpha else 0.0
        constant += term_a
        c1[i[e]] += term_c - term_a
        c1[j[e]] -= term_c
        cap[e] = term_b + term_c - term_a
        out_cap[i[e]] += cap[e]
        in_cap[j[e]] += cap[e]
    for v in range(n):
        d = c1[v] - c0[v]
        if labels[v] == alpha or -d > in_cap[v]:
            state[v] = 1
        elif d > out_cap[v]:
            state[v] = 0
        else:
            state[v] = -1
    # cap (1 - x_i) x_j with a forced end: a data term of the free end, or a constant
    n_edges = 0
    for e in range(m):
        if cap[e] == 0.0:
            continue
        si, sj = state[i[e]], state[j[e]]
        if si < 0 and sj < 0:
            ei[n_edges], ej[n_edges], ecap[n_edges] = i[e], j[e], cap[e]
            n_edges += 1
        elif si < 0:
            if sj == 1:
                c0[i[e]] += cap[e]
        elif sj < 0:
            if si == 0:
                c1[j[e]] += cap[e]
        elif si == 0 and sj == 1:
            constant += cap[e]
    n_free = 0
    for v in range(n):
        if state[v] < 0:
            local[v] = n_free
            c0[n_free], c1[n_free] = c0[v], c1[v]
            n_free += 1
        else:
            constant += c1[v] if state[v] == 1 else c0[v]
    for e in range(n_edges):
        ei[e], ej[e] = local[ei[e]], local[ej[e]]
    return n_free, n_edges, constant


class ExpansionMoves:
    """Alpha-expansion moves on one graph (inputs assumed validated).

    The buffers of the reduced graph are allocated once; the current data costs are
    kept until the labeling changes (most moves of the later cycles are rejected).
    """

    def __init__(self, unary: np.ndarray, edges: np.ndarray, weights: np.ndarray) -> None:
        n, m = unary.shape[0], edges.shape[0]
        self.unary_t = np.ascontiguousarray(unary.T)  # unary_t[alpha]: contiguous column
        self.unary = unary
        self.i, self.j = np.ascontiguousarray(edges[:, 0]), np.ascontiguousarray(edges[:, 1])
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)
        self.rows = np.arange(n)
        self.no_reverse = np.zeros(m)
        self.state = np.empty(n, dtype=np.int8)
        # c0, c1, cap, out_cap, in_cap, state, local, ei, ej, ecap of _reduced_move_graph
        self.buffers = (np.empty(n), np.empty(n), np.empty(m), np.empty(n), np.empty(n),
                        self.state, np.empty(n, dtype=np.int32), np.empty(m, dtype=np.int32),
                        np.empty(m, dtype=np.int32), np.empty(m))
        self._labels: np.ndarray | None = None

    def __call__(self, labels: np.ndarray, alpha: int, beta: None = None
                 ) -> tuple[np.ndarray, float, float]:
        """Best alpha-expansion of ``labels``: ``(new_labels, cut, constant)``.

        ``energy(new_labels) == cut + constant`` (up to rounding) and it is the least
        energy over all labelings one expansion away.
        """
        if labels is not self._labels:
            self._labels, self.cost0 = labels, self.unary[self.rows, labels]
        n_free, n_edges, constant = _reduced_move_graph(
            labels, alpha, self.cost0, self.unary_t[alpha], self.i, self.j, self.weights,
            *self.buffers)
        switch = self.state == 1
        cut = 0.0
        if n_free:
            c0, c1, _, _, _, _, _, ei, ej, ecap = self.buffers
            x, cut, free_constant = binary_cut(c0[:n_free], c1[:n_free], ei[:n_edges],
                                               ej[:n_edges], ecap[:n_edges],
                                               self.no_reverse[:n_edges])
            switch[self.state < 0] = x
            constant += free_constant
        return np.where(switch, alpha, labels), cut, constant


def expansion_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray,
                     labels: np.ndarray, current: float, max_cycles: int,
                     callback: Callable[[Move], None] | None
                     ) -> tuple[np.ndarray, list[float], bool]:
    """Expansion cycles over labels ``0..C-1`` until no expansion lowers the energy."""
    n_labels = unary.shape[1]
    return run_cycles(labels, current, [(alpha, None) for alpha in range(n_labels)],
                      ExpansionMoves(unary, edges, weights), max_cycles, callback)
