"""Occurrence statistics: P(element present | scene) over labeled scenes ([Dual-task] §3.3 (1)).

An element is *present* in a scene when it has at least ``min_points`` points, or at
least ``min_fraction`` of the scene's labeled points (the fraction rule keeps small or
subsampled clouds usable). A count of zero is never present.
"""

from __future__ import annotations

import logging
import numbers

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param
from rules._validation import check_counts, check_scene_labels
from rules.defaults import DEFAULT_MIN_FRACTION, DEFAULT_MIN_POINTS

log = logging.getLogger(__name__)



def presence_matrix(element_counts: ArrayLike, *, min_points: int = DEFAULT_MIN_POINTS,
                    min_fraction: float = DEFAULT_MIN_FRACTION) -> np.ndarray:
    """Which elements are present in each scene.

    Parameters
    ----------
    element_counts : array-like of shape (n_samples, n_elements), non-negative integers
        Points of each element class in each labeled scene (``np.bincount`` of its labels).
    min_points : int, default=50
        An element with at least this many points is present (≥ 1).
    min_fraction : float, default=0.005
        An element with at least this fraction of the scene's points (the row sum) is
        present too, in [0, 1].

    Returns
    -------
    present : ndarray of shape (n_samples, n_elements), bool
        ``count > 0 and (count >= min_points or count >= min_fraction * row_sum)``.

    Examples
    --------
    >>> presence_matrix([[100, 3, 0], [10, 1, 0]], min_points=50, min_fraction=0.2).tolist()
    [[True, False, False], [True, False, False]]
    """
    counts = check_counts(element_counts)
    return _presence(counts, check_param(min_points, "min_points", numbers.Integral, min_val=1),
                     check_param(min_fraction, "min_fraction", numbers.Real, min_val=0, max_val=1))


def occurrence_table(element_counts: ArrayLike, scene_labels: ArrayLike, *,
                     n_scenes: int | None = None, min_points: int = DEFAULT_MIN_POINTS,
                     min_fraction: float = DEFAULT_MIN_FRACTION) -> np.ndarray:
    """Occurrence probability of every element in every scene type.

    Parameters
    ----------
    element_counts : array-like of shape (n_samples, n_elements), non-negative integers
        Points of each element class in each labeled scene sample.
    scene_labels : array-like of shape (n_samples,), int
        Scene type index of each sample, in [0, n_scenes).
    n_scenes : int, optional
        Number of scene types; default ``max(scene_labels) + 1``.
    min_points, min_fraction
        Presence thresholds, as in :func:`presence_matrix`.

    Returns
    -------
    occurrence : ndarray of shape (n_scenes, n_elements), float64
        ``occurrence[s, e]`` = fraction of the samples of scene ``s`` in which element
        ``e`` is present; NaN for a scene type with no sample (logged as a warning).

    Examples
    --------
    >>> occurrence_table([[60, 0], [70, 80], [0, 90]], [0, 0, 1], min_points=50).tolist()
    [[1.0, 0.5], [0.0, 1.0]]
    """
    counts = check_counts(element_counts)
    labels = np.asarray(scene_labels)
    if n_scenes is None:
        n_scenes = int(labels.max()) + 1 if labels.size and labels.ndim == 1 else 1
    n_scenes = check_param(n_scenes, "n_scenes", numbers.Integral, min_val=1)
    labels = check_scene_labels(labels, len(counts), n_scenes)
    present = _presence(counts, check_param(min_points, "min_points", numbers.Integral, min_val=1),
                        check_param(min_fraction, "min_fraction", numbers.Real, min_val=0, max_val=1))
    return _occurrence(present, labels, n_scenes)[0]


def _presence(counts: np.ndarray, min_points: int, min_fraction: float) -> np.ndarray:
    # counts: validated int64 (n, E)
    totals = counts.sum(axis=1, keepdims=True)
    return (counts > 0) & ((counts >= min_points) | (counts >= min_fraction * totals))


def _occurrence(present: np.ndarray, labels: np.ndarray,
                n_scenes: int) -> tuple[np.ndarray, np.ndarray]:
    # present: bool (n, E); labels: int64 (n,) in [0, n_scenes). Returns (occurrence, n_per_scene).
    n_per_scene = np.bincount(labels, minlength=n_scenes)
    hits = np.zeros((n_scenes, present.shape[1]), dtype=np.float64)
    np.add.at(hits, labels, present)
    with np.errstate(invalid="ignore", divide="ignore"):
        occurrence = hits / n_per_scene[:, None]
    empty = np.flatnonzero(n_per_scene == 0)
    if empty.size:
        log.warning("no sample of scene index(es) %s: their occurrence is undefined (NaN)",
                    empty.tolist())
    return occurrence, n_per_scene
