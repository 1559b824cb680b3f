"""Exact minimisation by enumerating every labeling: the oracle for tiny graphs."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mrf.result import Move

#: Largest number of labelings ``C ** V`` the exact solver enumerates.
MAX_STATES = 1 << 20
_CHUNK = 1 << 15


def exact_cycles(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray,
                 current: float, max_cycles: int, callback: Callable[[Move], None] | None
                 ) -> tuple[np.ndarray, list[float], bool]:
    """Global minimum over all ``C ** V`` labelings (first in enumeration order on ties).

    Node 0 is the fastest-varying digit of the enumeration. ``max_cycles`` is unused:
    there is exactly one "cycle". Inputs are assumed validated.
    """
    n, n_labels = unary.shape
    n_states = n_labels ** n
    if n_states > MAX_STATES:
        raise ValueError(f"the exact solver would enumerate {n_labels}**{n} = {n_states:.3g} "
                         f"labelings (limit {MAX_STATES}); use method='expansion' for graphs "
                         f"this large")
    place = n_labels ** np.arange(n, dtype=np.int64)
    rows = np.arange(n)
    best_value, best_code = np.inf, 0
    for start in range(0, n_states, _CHUNK):
        codes = np.arange(start, min(start + _CHUNK, n_states), dtype=np.int64)
        states = (codes[:, None] // place) % n_labels
        values = unary[rows, states].sum(axis=1)
        values += (states[:, edges[:, 0]] != states[:, edges[:, 1]]) @ weights
        k = int(values.argmin())
        if values[k] < best_value:
            best_value, best_code = float(values[k]), int(codes[k])
    best = (best_code // place) % n_labels
    if best_value >= current:  # keep the initial labeling when it is already optimal
        return labels, [current, current], True
    return best, [current, best_value], True
