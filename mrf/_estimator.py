"""What :class:`mrf.SegmentMRF` and :class:`mrf.VoxelMRF` share: the estimator
machinery of :mod:`estimator_base` (``get_params`` / ``set_params`` / ``repr``, fitted
attributes that say when they are missing), one parameter check, and the point labels of
node labels."""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import BaseEstimator, check_param
from mrf.solvers import SOLVERS

#: (type, minimum, maximum, included bounds) of the parameters of both MRFs.
_RANGES: Mapping[str, tuple[type, float | None, float | None, str]] = {
    "lam": (numbers.Real, 0.0, None, "both"),
    "eta": (numbers.Real, 0.0, 1.0, "both"),  # a threshold on |<n_i, n_j>|
    "floor": (numbers.Real, 0.0, 1.0, "right"),
    "max_cycles": (numbers.Integral, 1, None, "both"),
    "voxel_size": (numbers.Real, 0.0, None, "neither"),  # metres
}


class PottsEstimator(BaseEstimator):
    """Base of the MRF estimators (not used on its own)."""

    def _validate_params(self) -> dict[str, Any]:
        """The parameters, checked and normalised (Python int/float).

        Raises
        ------
        ValueError
            A value out of range, or an unknown solver or connectivity.
        TypeError
            A value of the wrong type.
        """
        params = self.get_params()
        for name, value in params.items():
            if name in _RANGES:
                kind, low, high, bounds = _RANGES[name]
                params[name] = check_param(value, name, kind, min_val=low, max_val=high,
                                           include_boundaries=bounds)
        if params["method"] not in SOLVERS:
            raise ValueError(f"unknown MRF method {params['method']!r}; choose one of "
                             f"{sorted(SOLVERS)}")
        return params

    def fit_predict(self, probs: ArrayLike, *args: Any, **kwargs: Any) -> np.ndarray:
        """:meth:`fit` with the same arguments, then return ``point_labels_``."""
        return self.fit(probs, *args, **kwargs).point_labels_


def labels_to_points(node_labels: np.ndarray, node_ids: np.ndarray) -> np.ndarray:
    """Give every point its node's label; points with node id ``-1`` get ``-1``.

    ``node_ids`` must be validated ids in ``[-1, len(node_labels))``.
    """
    return np.where(node_ids >= 0, node_labels[node_ids], -1)
