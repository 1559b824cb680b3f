"""Alpha-expansion for Potts energies with per-edge weights (Boykov, Veksler, Zabih 2001).

An alpha-expansion move lets every node either keep its label or switch to ``alpha``.
With ``x_v = 1`` meaning "switch", the move energy is a submodular binary energy,
minimised exactly by one max-flow. For an edge (i, j) of weight ``w`` and current labels
``(a, b)`` the pairwise table is ``A = E(0,0) = w[a != b]``, ``B = E(0,1) = w[a != alpha]``,
``C = E(1,0) = w[alpha != b]``, ``D = E(1,1) = 0``; it is written as
``A + (C - A) x_i - C x_j + (B + C - A) (1 - x_i) x_j`` where ``B + C - A >= 0`` is the
triangle inequality of the Potts metric. The linear parts go into the terminal edges,
``B + C - A`` into a directed edge i -> j, all inserted as numpy arrays.

Expansion's local minimum is within a factor 2 of the global optimum for Potts
(Boykov et al., Theorem 6.1).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mrf._graphcut import binary_cut, run_cycles
from mrf.result import Move


class ExpansionMoves:
    """Alpha-expansion moves on one graph (inputs assumed validated).

    Terms that depend only on the current labeling (labels at the edge ends, the
    current pairwise and data costs) are kept until the labeling changes: most moves
    of the later cycles are rejected, so they reuse them.
    """

    def __init__(self, unary: np.ndarray, edges: np.ndarray, weights: np.ndarray) -> None:
        self.unary_t = np.ascontiguousarray(unary.T)  # unary_t[alpha]: contiguous column
        self.unary = unary
        self.i, self.j = edges[:, 0], edges[:, 1]
        self.i32, self.j32 = self.i.astype(np.int32), self.j.astype(np.int32)
        self.weights = weights
        self.no_reverse = np.zeros_like(weights)
        self.rows = np.arange(unary.shape[0])
        self._labels: np.ndarray | None = None

    def _cache(self, labels: np.ndarray) -> None:
        if labels is not self._labels:
            self._labels = labels
            self.a, self.b = labels[self.i], labels[self.j]
            self.same = np.where(self.a != self.b, self.weights, 0.0)  # A = w [a != b]
            self.cost0 = self.unary[self.rows, labels]

    def __call__(self, labels: np.ndarray, alpha: int, beta: None = None
                 ) -> tuple[np.ndarray, float, float]:
        """Best alpha-expansion of ``labels``: ``(new_labels, cut, constant)``.

        ``energy(new_labels) == cut + constant`` (up to rounding) and it is the least
        energy over all labelings one expansion away.
        """
        self._cache(labels)
        n = labels.shape[0]
        keep_i = self.weights.copy()  # B = w [a != alpha]
        keep_i[self.a == alpha] = 0.0
        keep_j = self.weights.copy()  # C = w [b != alpha]
        keep_j[self.b == alpha] = 0.0
        cost1 = (self.unary_t[alpha] + np.bincount(self.i, keep_j - self.same, n)
                 - np.bincount(self.j, keep_j, n))
        cap = keep_i + keep_j - self.same
        x, cut, constant = binary_cut(self.cost0, cost1, self.i32, self.j32, cap,
                                      self.no_reverse)
        return np.where(x, alpha, labels), cut, constant + float(self.same.sum())


def expansion_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray,
                     labels: np.ndarray, current: float, max_cycles: int,
                     callback: Callable[[Move], None] | None
                     ) -> tuple[np.ndarray, list[float], bool]:
    """Expansion cycles over labels ``0..C-1`` until no expansion lowers the energy."""
    n_labels = unary.shape[1]
    return run_cycles(labels, current, [(alpha, None) for alpha in range(n_labels)],
                      ExpansionMoves(unary, edges, weights), max_cycles, callback)
