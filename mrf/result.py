"""The result types: :class:`MRFResult` of every solver, :class:`MRFLabeling` of the
function forms of the MRF estimators."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np


@dataclass
class MRFResult:
    """Outcome of an MRF solver.

    Attributes
    ----------
    labels : ndarray of shape (n_nodes,), int64
        The final labeling.
    energy : float
        Its energy, recomputed from scratch.
    history : list of float
        Energy of the initial labeling, then after every cycle (non-increasing).
    iterations : int
        Number of cycles run (``len(history) - 1``).
    time : float
        Wall-clock seconds spent in the solver.
    method : str
        Name of the solver in :data:`mrf.SOLVERS`.
    converged : bool
        False when the solver stopped at ``max_cycles`` while still improving.
    """

    labels: np.ndarray
    energy: float
    history: list[float] = field(default_factory=list)
    iterations: int = 0
    time: float = 0.0
    method: str = ""
    converged: bool = True

    def summary(self) -> dict:
        """A JSON-friendly dict of everything but the labels."""
        return {"method": self.method, "energy": self.energy, "history": list(self.history),
                "iterations": self.iterations, "time": self.time, "converged": self.converged}


class Move(NamedTuple):
    """An accepted graph-cut move, passed to a solver's ``callback``.

    ``energy(labels) == cut + constant`` holds up to rounding: ``cut`` is the max-flow
    value of the move's graph and ``constant`` collects the terms the graph leaves out.
    """

    labels: np.ndarray
    alpha: int
    beta: int | None
    cut: float
    constant: float


class MRFLabeling(NamedTuple):
    """What :func:`mrf.segment_mrf` and :func:`mrf.voxel_mrf` return.

    Attributes
    ----------
    point_labels : ndarray of shape (n_points,), int64
        Label of every point (-1 for points without a node).
    result : MRFResult
        The solver's result over the nodes (segments or voxels).
    """

    point_labels: np.ndarray
    result: MRFResult
