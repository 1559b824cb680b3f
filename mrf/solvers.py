"""One entry point, :func:`solve`, over a registry of Potts MRF solvers.

Every solver minimises ``E(y) = sum_v U[v, y_v] + sum_(i,j) w_ij [y_i != y_j]`` from an
initial labeling (default: the unary argmin) and returns an :class:`~mrf.result.MRFResult`.
"""

from __future__ import annotations

import logging
import numbers
import time
from collections.abc import Callable
from dataclasses import dataclass

from numpy.typing import ArrayLike

from estimator_base import check_param
from mrf._graphcut import CycleFn, reordered
from mrf._validation import check_graph, check_labels
from mrf.energy import _energy
from mrf.exact import exact_cycles
from mrf.expansion import expansion_cycles
from mrf.icm import icm_cycles
from mrf.result import Move, MRFResult
from mrf.swap import swap_cycles

logger = logging.getLogger(__name__)

@dataclass(frozen=True)
class Solver:
    """A registered solver: its cycle function, whether it makes graph-cut moves
    (and so can report them to a ``callback``), and a one-line description."""

    run: CycleFn
    graph_cut: bool
    description: str


#: Solvers by name; ``solve(method=...)`` picks one.
SOLVERS: dict[str, Solver] = {
    "expansion": Solver(reordered(expansion_cycles), True,
                        "alpha-expansion graph cuts (within 2x of the optimum for Potts)"),
    "swap": Solver(reordered(swap_cycles), True, "alpha-beta swap graph cuts"),
    "icm": Solver(icm_cycles, False, "iterated conditional modes (weak; for contrast)"),
    "exact": Solver(exact_cycles, False, "brute force over all labelings (tiny graphs only)"),
}


def solve(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike, method: str = "expansion",
          init: ArrayLike | None = None, max_cycles: int = 100,
          callback: Callable[[Move], None] | None = None) -> MRFResult:
    """Minimise a Potts MRF energy over a graph.

    Parameters
    ----------
    unary : array-like of shape (n_nodes, n_labels), float
        Data costs ``U[v, l]``, finite (any sign).
    edges : array-like of shape (n_edges, 2), int
        Node pairs; no self-loops. Repeated pairs add their weights.
    weights : array-like of shape (n_edges,), float >= 0
        Potts weights ``w_ij`` (already including ``lambda``; see
        :func:`mrf.pairwise_weights`).
    method : {"expansion", "swap", "icm", "exact"}, default="expansion"
        Solver name in :data:`SOLVERS`.
    init : array-like of shape (n_nodes,), int, optional
        Initial labeling; default ``unary.argmin(axis=1)``.
    max_cycles : int, default=100
        Most cycles: one pass over all labels (expansion), label pairs (swap), or one
        round of independent moves (ICM). Ignored by ``exact``.
    callback : callable, optional
        Called with a :class:`~mrf.result.Move` after every accepted graph-cut move
        (``expansion`` and ``swap`` only), e.g. to check ``cut + constant == energy``.

    Returns
    -------
    MRFResult
        ``history[0]`` is the initial labeling's energy; ``history`` never increases.

    Raises
    ------
    ValueError
        For malformed inputs (see :func:`mrf.check_graph`), an unknown method, or a
        callback given to a solver that makes no graph-cut moves.

    Examples
    --------
    >>> import numpy as np
    >>> unary = np.array([[0.0, 1.0], [0.6, 0.0], [0.0, 1.0]])
    >>> result = solve(unary, [[0, 1], [1, 2]], [0.5, 0.5])
    >>> result.labels.tolist(), result.history  # the last cycle finds no improvement
    ([0, 0, 0], [1.0, 0.6, 0.6])
    """
    unary, edges, weights = check_graph(unary, edges, weights)
    if method not in SOLVERS:
        raise ValueError(f"unknown MRF method {method!r}; choose one of {sorted(SOLVERS)}")
    solver = SOLVERS[method]
    max_cycles = check_param(max_cycles, "max_cycles", numbers.Integral, min_val=1)
    if callback is not None and not solver.graph_cut:
        graph_cut = sorted(name for name, s in SOLVERS.items() if s.graph_cut)
        raise ValueError(f"method {method!r} makes no graph-cut moves, so it takes no "
                         f"callback; use one of {graph_cut} or drop the callback")
    labels = (unary.argmin(axis=1) if init is None
              else check_labels(init, *unary.shape, name="init"))
    start = time.perf_counter()
    labels, history, converged = solver.run(unary, edges, weights, labels,
                                            _energy(labels, unary, edges, weights),
                                            max_cycles, callback)
    elapsed = time.perf_counter() - start
    if not converged:
        logger.warning("%s stopped after max_cycles=%d cycles while still improving; raise "
                       "max_cycles for a local minimum", method, max_cycles)
    result = MRFResult(labels=labels, energy=_energy(labels, unary, edges, weights),
                       history=history, iterations=len(history) - 1, time=elapsed,
                       method=method, converged=converged)
    logger.info("%s on %d nodes, %d edges, %d labels: energy %.6g -> %.6g in %d cycle(s), "
                "%.3f s", method, unary.shape[0], edges.shape[0], unary.shape[1], history[0],
                result.energy, result.iterations, elapsed)
    return result


def alpha_expansion(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike, *,
                    init: ArrayLike | None = None, max_cycles: int = 100,
                    callback: Callable[[Move], None] | None = None) -> MRFResult:
    """:func:`solve` with ``method="expansion"``."""
    return solve(unary, edges, weights, "expansion", init, max_cycles, callback)


def alpha_beta_swap(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike, *,
                    init: ArrayLike | None = None, max_cycles: int = 100,
                    callback: Callable[[Move], None] | None = None) -> MRFResult:
    """:func:`solve` with ``method="swap"``."""
    return solve(unary, edges, weights, "swap", init, max_cycles, callback)


def icm(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike, *,
        init: ArrayLike | None = None, max_cycles: int = 100) -> MRFResult:
    """:func:`solve` with ``method="icm"``."""
    return solve(unary, edges, weights, "icm", init, max_cycles)


def brute_force(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike, *,
                init: ArrayLike | None = None) -> MRFResult:
    """:func:`solve` with ``method="exact"`` (at most :data:`mrf.exact.MAX_STATES` labelings)."""
    return solve(unary, edges, weights, "exact", init)
