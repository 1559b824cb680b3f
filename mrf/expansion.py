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


def expansion_move(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray,
                   labels: np.ndarray, alpha: int) -> tuple[np.ndarray, float, float]:
    """Best alpha-expansion of ``labels``: ``(new_labels, cut, constant)``.

    ``energy(new_labels) == cut + constant`` (up to rounding) and it is the least
    energy over all labelings one expansion away. Inputs are assumed validated.
    """
    n = unary.shape[0]
    i, j = edges[:, 0], edges[:, 1]
    a, b = labels[i], labels[j]
    same = weights * (a != b)
    keep_i = weights * (a != alpha)
    keep_j = weights * (b != alpha)
    cost0 = unary[np.arange(n), labels]
    cost1 = (unary[:, alpha] + np.bincount(i, weights=keep_j - same, minlength=n)
             - np.bincount(j, weights=keep_j, minlength=n))
    cap = keep_i + keep_j - same
    x, cut, constant = binary_cut(cost0, cost1, i, j, cap, np.zeros_like(cap))
    return np.where(x, alpha, labels), cut, constant + float(same.sum())


def expansion_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray,
                     labels: np.ndarray, current: float, max_cycles: int,
                     callback: Callable[[Move], None] | None
                     ) -> tuple[np.ndarray, list[float], bool]:
    """Expansion cycles over labels ``0..C-1`` until no expansion lowers the energy."""
    n_labels = unary.shape[1]
    return run_cycles(
        labels, current, lambda: ((alpha, None) for alpha in range(n_labels)),
        lambda y, alpha, _: expansion_move(unary, edges, weights, y, alpha),
        max_cycles, callback)
