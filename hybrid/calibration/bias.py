"""Per-class decision biases: label by ``argmax_c log p(c) + b_c`` with the ``b`` that
maximises mIoU.

The argmax of calibrated probabilities minimises the expected number of wrong points, so
it favours the large classes: a cushion segment at 0.45 cushion / 0.55 sofa goes to the
sofa, and the cushion's IoU falls to 0 while the sofa's barely moves. mIoU weighs every
class the same; its optimal decision gives small classes a head start, a class-wise shift
of the log-probabilities (the "logit adjustment" of long-tailed classification).

The biases are fitted on validation rooms by coordinate ascent over a grid, on *decision
units*: for the segment labelings, segments with their mean log-likelihoods and truth
histograms (and the points outside every segment); for the point labelings, labeled
points. The fit is then scaled down by the factor of best cross-validated mIoU (fits on
half the rooms scored on the other half: full-strength biases of one half over-shoot on
the other). They change the labels only: the probabilities the pipeline reports stay the
calibrated ones.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from hybrid.metrics import segmentation_scores

#: Validation mIoU one coordinate step must gain to be taken (a hundredth of a point:
#: steps below it are ties between grid values).
STEP_GAIN = 1e-4


def check_class_bias(bias: object, n_classes: int | None = None,
                     name: str = "class_bias") -> np.ndarray | None:
    """``bias`` (the option ``name``) as a float64 array of finite values (``n_classes`` of
    them when given), or None.

    Raises
    ------
    ValueError
        Not a list of finite numbers, or a length other than ``n_classes``.
    """
    if bias is None:
        return None
    values = list(bias) if isinstance(bias, list | tuple | np.ndarray) else None
    if values is None or any(isinstance(v, bool) or not isinstance(v, int | float | np.number)
                             for v in values) or not np.isfinite(values).all():
        raise ValueError(f"{name} must be a list of finite numbers (one per class) or null, "
                         f"got {bias!r}")
    if n_classes is not None and len(values) != n_classes:
        raise ValueError(f"{name} has {len(values)} values for the model's {n_classes} "
                         "classes (one per class)")
    return np.asarray(values, np.float64)


def apply_class_bias(probs: ArrayLike, bias: ArrayLike | None) -> np.ndarray:
    """Shift probabilities by per-class log-biases: ``p_b(c) ∝ p(c) · exp(b_c)``.

    Parameters
    ----------
    probs : array-like of shape (n, n_classes), float in [0, 1]
    bias : array-like of shape (n_classes,), or None
        None (or all zeros) returns ``probs`` unchanged.

    Returns
    -------
    ndarray of the shape and floating dtype of ``probs``; rows sum to 1 (an all-zero row
    stays zero). Per-point renormalisation adds the same constant to every class of a
    point, so segment and MRF labelings of ``p_b`` are those of ``log p + b``.

    Examples
    --------
    >>> apply_class_bias([[0.6, 0.4]], [0.0, np.log(2.0)]).round(4)   # 0.6 : 0.8
    array([[0.4286, 0.5714]])
    """
    probs = np.asarray(probs)
    if probs.dtype.kind != "f":
        probs = probs.astype(np.float64)
    if bias is None:
        return probs
    bias = np.asarray(bias, np.float64)
    if not bias.any():
        return probs
    shifted = probs.astype(np.float64) * np.exp(bias - bias.max())
    total = shifted.sum(axis=-1, keepdims=True)
    return np.divide(shifted, total, out=np.zeros_like(shifted),
                     where=total > 0).astype(probs.dtype)


def unit_confusion(scores: np.ndarray, truth: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """Confusion matrix (rows = truth) of labeling every unit ``argmax(scores + bias)``.

    ``scores`` (n_units, C): log-likelihoods; ``truth``: (n_units, C) labeled points of
    each true class in each unit, or (n_units,) the true class of single points.
    """
    n_classes = scores.shape[1]
    predicted = (scores + bias).argmax(axis=1)
    if truth.ndim == 1:
        return np.bincount(truth * n_classes + predicted,
                           minlength=n_classes * n_classes).reshape(n_classes, n_classes)
    return truth.T @ np.eye(n_classes, dtype=truth.dtype)[predicted]


def fit_class_bias(scores: ArrayLike, truth: ArrayLike, grid: ArrayLike, *,
                   passes: int = 3) -> tuple[np.ndarray, float, float]:
    """Per-class biases maximising the pooled mIoU of ``argmax(scores + b)``.

    Coordinate ascent from ``b = 0``: each pass tries every grid value for each class in
    turn and keeps the best one when it gains more than :data:`STEP_GAIN`; it stops after
    ``passes`` passes or a pass that changed nothing. Ties keep the current value.

    Parameters
    ----------
    scores : array-like of shape (n_units, n_classes), float
        Log-likelihood of each class for each decision unit (segment or point).
    truth : array-like of shape (n_units, n_classes) or (n_units,), int
        Labeled points of each true class in each unit, or the true class of each unit
        (single points).
    grid : array-like of float
        Candidate values of every bias (should hold 0).
    passes : int, default=3

    Returns
    -------
    bias : ndarray of shape (n_classes,), float64
    miou_before, miou_after : float
        Pooled mIoU at ``b = 0`` and at ``bias``.
    """
    scores = np.asarray(scores, np.float64)
    truth = np.asarray(truth, np.int64)
    grid = np.asarray(grid, np.float64)
    n_classes = scores.shape[1]

    def miou(bias: np.ndarray) -> float:
        return float(segmentation_scores(unit_confusion(scores, truth, bias)).miou)

    bias = np.zeros(n_classes)
    before = best = miou(bias)
    for _ in range(passes):
        changed = False
        for c in range(n_classes):
            for value in grid:
                if value == bias[c]:
                    continue
                trial = bias.copy()
                trial[c] = value
                score = miou(trial)
                if score > best + STEP_GAIN:
                    best, bias, changed = score, trial, True
        if not changed:
            break
    return bias, before, best


def shrink_class_bias(scores: ArrayLike, truth: ArrayLike, groups: ArrayLike, grid: ArrayLike,
                      shrinkages: ArrayLike, *, folds: int = 2, passes: int = 3) -> dict:
    """Biases fitted on all units, scaled by the shrinkage of best cross-validated mIoU.

    Units are split into ``folds`` by ``groups % folds`` (a group is a room, so a room's
    units stay together); for each fold, :func:`fit_class_bias` on the other folds gives
    ``b_k``, and every ``s * b_k`` is scored on the fold. The shrinkage ``s`` of the best
    pooled held-out mIoU (ties: the smaller) scales the fit on all units. With fewer than
    two non-empty folds there is nothing to cross-validate: ``s = 1``.

    Parameters
    ----------
    scores, truth
        As :func:`fit_class_bias`.
    groups : array-like of shape (n_units,), int >= 0
        Room of each unit.
    grid : array-like of float
    shrinkages : array-like of float in [0, 1]
        Candidate scale factors (should hold 0: no biases).

    Returns
    -------
    dict
        ``bias`` (n_classes,) the scaled biases, ``fitted`` the fit on all units,
        ``shrinkage``, ``cv_miou`` (shrinkage -> pooled held-out mIoU; empty without
        folds), ``miou_before`` / ``miou_after`` on all units at no bias and at ``bias``.
    """
    scores = np.asarray(scores, np.float64)
    truth = np.asarray(truth, np.int64)
    fold_of = np.asarray(groups, np.int64) % folds
    shrinkages = sorted(float(v) for v in shrinkages)
    fitted, before, _ = fit_class_bias(scores, truth, grid, passes=passes)
    n_classes = scores.shape[1]
    cv_miou: dict[float, float] = {}
    if len(np.unique(fold_of)) >= 2:
        held_out = {v: np.zeros((n_classes, n_classes), np.int64) for v in shrinkages}
        for k in np.unique(fold_of):
            train, test = fold_of != k, fold_of == k
            fold_bias, _, _ = fit_class_bias(scores[train], truth[train], grid, passes=passes)
            for v in shrinkages:
                held_out[v] += unit_confusion(scores[test], truth[test], v * fold_bias)
        cv_miou = {v: float(segmentation_scores(m).miou) for v, m in held_out.items()}
        shrinkage = max(shrinkages, key=lambda v: (round(cv_miou[v], 12), -v))
    else:
        shrinkage = 1.0
    bias = shrinkage * fitted
    after = float(segmentation_scores(unit_confusion(scores, truth, bias)).miou)
    return {"bias": bias, "fitted": fitted, "shrinkage": shrinkage, "cv_miou": cv_miou,
            "miou_before": before, "miou_after": after}
