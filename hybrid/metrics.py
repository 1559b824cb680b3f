"""Segmentation scores from a confusion matrix ([Dual-task] §4.2, [DetSMRF] §4).

[Dual-task] prints its formulas (2)-(4) garbled; these are the standard definitions, with
the confusion matrix ``M`` (rows = truth, columns = prediction), ``TP_c = M[c, c]``,
``FN_c = sum_j M[c, j] - TP_c`` and ``FP_c = sum_i M[i, c] - TP_c``:

=============  =========================================================================
oacc           ``trace(M) / sum(M)`` (overall accuracy; equals micro precision, recall, F)
acc[c]         ``TP_c / (TP_c + FN_c)``: per-class accuracy, i.e. recall
macc           mean of ``acc`` over classes present in the truth
iou[c]         ``TP_c / (TP_c + FP_c + FN_c)``
miou           mean of ``iou`` over classes *present*: truth row sum > 0 **or**
               prediction column sum > 0 (a class predicted but never true counts, with
               IoU 0; a class absent from both is left out)
precision[c]   ``TP_c / (TP_c + FP_c)``
recall[c]      ``acc[c]``
f1[c]          ``2 P R / (P + R)``
micro_f        F from the pooled TP, FP, FN: equals ``oacc`` for single-label points
macro_f        mean of ``f1`` over classes present (as for ``miou``)
=============  =========================================================================

Calibration of probabilities: :func:`expected_calibration_error` (ECE, 15 equal-width
confidence bins, as Guo et al., "On calibration of modern neural networks", ICML 2017).
On few samples (a test split's 60 scenes) the binned ECE is biased upwards:
:func:`calibrated_ece_reference` gives what a perfectly calibrated model with the same
confidences would show, the yardstick for such an ECE.

Per-class values of a class absent from both truth and prediction are NaN (0/0) and
never enter a mean. For a present class, an undefined precision (never predicted) or
recall (never true) is 0, as scikit-learn's ``zero_division=0``; so ``macro_f`` equals
``sklearn.metrics.f1_score(..., labels=present, average="macro")`` and ``iou`` equals
``jaccard_score(..., average=None)``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from hybrid.config import check_number


@dataclass(frozen=True)
class SegmentationScores:
    """Scores of a labeling; see the module docstring for the definitions.

    Attributes
    ----------
    oacc, macc, miou, micro_f, macro_f : float
        Summary scores in [0, 1] (NaN when the matrix is empty).
    acc, iou, precision, recall, f1 : ndarray of shape (n_classes,), float64
        Per-class scores (``acc`` is ``recall``); NaN for classes absent from truth and
        prediction; 0 where a present class has an undefined precision or recall.
    present : ndarray of shape (n_classes,), bool
        Classes in the truth or the prediction; ``miou`` and ``macro_f`` average these.
    support : ndarray of shape (n_classes,), int64
        Points of each class in the truth.
    class_names : tuple of str
        Names for reports (``"0"``, ``"1"``, ... when none were given).
    """

    oacc: float
    macc: float
    miou: float
    micro_f: float
    macro_f: float
    acc: np.ndarray
    iou: np.ndarray
    precision: np.ndarray
    recall: np.ndarray
    f1: np.ndarray
    present: np.ndarray
    support: np.ndarray
    class_names: tuple[str, ...]

    def to_dict(self) -> dict:
        """Plain JSON-ready dict; per-class values keyed by class name (None for NaN)."""
        out = {}
        for key, value in asdict(self).items():
            if isinstance(value, np.ndarray):
                out[key] = {n: _plain(v) for n, v in zip(self.class_names, value, strict=True)}
            elif key != "class_names":
                out[key] = _plain(value)
        out["class_names"] = list(self.class_names)
        return out


def confusion_matrix(
    y_true: np.ndarray, y_pred: np.ndarray, n_classes: int, ignore_index: int = -1
) -> np.ndarray:
    """Count (truth, prediction) pairs.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_points,), int
        Class indices in ``[0, n_classes)``.
    n_classes : int
        Number of classes C.
    ignore_index : int, default=-1
        Points whose *truth* equals this are left out (unlabeled points).

    Returns
    -------
    ndarray of shape (C, C), int64
        ``M[i, j]`` = points of true class i predicted as j.

    Raises
    ------
    ValueError
        On different lengths, non-integer labels, ``n_classes < 1`` or labels outside
        ``[0, n_classes)`` (after removing ``ignore_index`` from the truth).

    Examples
    --------
    >>> confusion_matrix([0, 0, 1, -1], [0, 1, 1, 0], n_classes=2)
    array([[1, 1],
           [0, 1]])
    """
    y_true = _as_labels(y_true, "y_true")
    y_pred = _as_labels(y_pred, "y_pred")
    if y_true.shape != y_pred.shape:
        raise ValueError(f"y_true and y_pred must have the same length, got {len(y_true)} "
                         f"and {len(y_pred)}")
    n_classes = check_number(n_classes, "n_classes", numbers.Integral, min_val=1)
    keep = y_true != ignore_index
    y_true, y_pred = y_true[keep], y_pred[keep]
    for what, labels in (("y_true", y_true), ("y_pred", y_pred)):
        if labels.size and (labels.min() < 0 or labels.max() >= n_classes):
            raise ValueError(
                f"{what} holds labels in [{labels.min()}, {labels.max()}] but n_classes="
                f"{n_classes} allows [0, {n_classes - 1}]; map them or set ignore_index"
            )
    counts = np.bincount(y_true * n_classes + y_pred, minlength=n_classes * n_classes)
    return counts.reshape(n_classes, n_classes).astype(np.int64)


def segmentation_scores(
    confusion: np.ndarray, class_names: Sequence[str] | None = None
) -> SegmentationScores:
    """All the scores of this module from a confusion matrix (rows = truth).

    Parameters
    ----------
    confusion : array-like of shape (C, C), non-negative integers
        As returned by :func:`confusion_matrix`.
    class_names : sequence of str of length C, optional
        For :meth:`SegmentationScores.to_dict`.

    Returns
    -------
    SegmentationScores

    Raises
    ------
    ValueError
        If ``confusion`` is not square, has negative or non-integer counts, or
        ``class_names`` has the wrong length.

    Examples
    --------
    >>> s = segmentation_scores([[3, 1], [0, 4]])
    >>> round(s.oacc, 3), round(s.miou, 3)
    (0.875, 0.775)
    """
    m = np.asarray(confusion)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise ValueError(f"confusion must be a non-empty square (C, C) matrix, got shape {m.shape}")
    if m.dtype.kind not in "iuf" or (m.dtype.kind == "f" and (m != np.round(m)).any()):
        raise ValueError(f"confusion must hold integer counts, got dtype {m.dtype}")
    if (m < 0).any():
        raise ValueError("confusion holds negative counts")
    m = m.astype(np.float64)
    c = len(m)
    names = tuple(str(i) for i in range(c)) if class_names is None else tuple(class_names)
    if len(names) != c:
        raise ValueError(f"class_names has {len(names)} names for a {c}x{c} matrix")
    tp = np.diag(m)
    truth, predicted = m.sum(axis=1), m.sum(axis=0)
    fn, fp = truth - tp, predicted - tp
    present = (truth > 0) | (predicted > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        recall = tp / truth
        precision = tp / predicted
        iou = tp / (tp + fp + fn)
        f1 = 2 * tp / (2 * tp + fp + fn)  # = 2PR/(P+R), and 0 when TP = 0 < FP + FN
        total = m.sum()
        oacc = float(tp.sum() / total) if total else float("nan")
    precision = np.where(present, np.nan_to_num(precision, nan=0.0), np.nan)
    recall = np.where(present, np.nan_to_num(recall, nan=0.0), np.nan)
    macc = _mean(recall[truth > 0])
    return SegmentationScores(
        oacc=oacc, macc=macc, miou=_mean(iou[present]), micro_f=oacc,
        macro_f=_mean(f1[present]), acc=recall, iou=iou, precision=precision,
        recall=recall, f1=f1, present=present, support=truth.astype(np.int64),
        class_names=names,
    )


def expected_calibration_error(probs: np.ndarray, labels: np.ndarray, n_bins: int = 15,
                               ignore_index: int = -1) -> float:
    """Expected calibration error of class probabilities.

    Each sample's confidence is its largest probability, its prediction the argmax.
    Confidences fall into ``n_bins`` equal-width bins ``(b/n, (b+1)/n]`` (a confidence of
    exactly 0 joins the first); ``ECE = sum_b |B_b| / n * |acc(B_b) - conf(B_b)|`` with
    ``acc`` the fraction of right predictions and ``conf`` the mean confidence in the bin.

    Parameters
    ----------
    probs : array-like of shape (n_samples, n_classes), float in [0, 1]
        One probability row per sample (points or scenes).
    labels : array-like of shape (n_samples,), int
        True class of each sample.
    n_bins : int, default=15
    ignore_index : int, default=-1
        Samples with this label are left out.

    Returns
    -------
    float
        In [0, 1]; NaN when no sample is left.

    Raises
    ------
    ValueError
        On a shape mismatch, probabilities outside [0, 1], labels outside
        ``[0, n_classes)`` or ``n_bins < 1``.

    Examples
    --------
    >>> p = [[0.9, 0.1], [0.8, 0.2], [0.6, 0.4], [0.3, 0.7]]
    >>> round(expected_calibration_error(p, [0, 1, 0, 1], n_bins=5), 6)
    0.25
    """
    probs = np.asarray(probs, dtype=np.float64)
    labels = _as_labels(labels, "labels")
    if probs.ndim != 2 or probs.shape[0] != labels.shape[0] or probs.shape[1] == 0:
        raise ValueError(f"probs must have shape (n_samples, n_classes) with one row per "
                         f"label, got {probs.shape} for {labels.shape[0]} labels")
    if probs.size and (not np.isfinite(probs).all() or probs.min() < 0 or probs.max() > 1 + 1e-6):
        raise ValueError("probs must be finite probabilities in [0, 1]; apply a softmax first")
    keep = labels != ignore_index
    probs, labels = probs[keep], labels[keep]
    if labels.size and (labels.min() < 0 or labels.max() >= probs.shape[1]):
        raise ValueError(f"labels lie in [{labels.min()}, {labels.max()}] but probs has "
                         f"{probs.shape[1]} classes")
    return binned_calibration_error(probs.max(axis=1), probs.argmax(axis=1) == labels, n_bins)


def binned_calibration_error(confidence: np.ndarray, right: np.ndarray, n_bins: int = 15
                             ) -> float:
    """ECE from each sample's confidence and whether its prediction was right.

    The same value as :func:`expected_calibration_error`, from two flat arrays, so that
    rooms can be pooled without keeping their probability matrices.

    Parameters
    ----------
    confidence : array-like of shape (n_samples,), float in [0, 1]
        Largest probability of each sample.
    right : array-like of shape (n_samples,), bool
        Whether the argmax was the true class.
    n_bins : int, default=15

    Returns
    -------
    float
        NaN for no samples.

    Examples
    --------
    >>> e = binned_calibration_error([0.9, 0.8, 0.6, 0.7], [True, False, True, True], n_bins=5)
    >>> round(e, 6)
    0.25
    """
    confidence = np.asarray(confidence, dtype=np.float64).ravel()
    right = np.asarray(right, dtype=np.float64).ravel()
    if confidence.shape != right.shape:
        raise ValueError(f"confidence and right must have the same length, got "
                         f"{confidence.size} and {right.size}")
    bins, n_bins = _confidence_bins(confidence, n_bins)
    if not confidence.size:
        return float("nan")
    gap = np.abs(np.bincount(bins, weights=right, minlength=n_bins)
                 - np.bincount(bins, weights=confidence, minlength=n_bins))
    # sum_b |B_b|/n * |acc_b - conf_b| = sum_b |sum right - sum conf| / n
    return float(gap.sum() / confidence.size)


def calibrated_ece_reference(confidence: np.ndarray, n_bins: int = 15, n_draws: int = 2000,
                             seed: int = 0) -> tuple[float, float]:
    """The ECE of a perfectly calibrated model with these confidences.

    Each sample is right with probability equal to its confidence; ``n_draws`` such
    draws of right and wrong are scored with :func:`binned_calibration_error`. A measured
    ECE near the mean of these draws is what sampling alone gives at this sample count.

    Parameters
    ----------
    confidence : array-like of shape (n_samples,), float in [0, 1]
        Largest probability of each sample.
    n_bins : int, default=15
    n_draws : int, default=2000
    seed : int, default=0

    Returns
    -------
    (mean, p95) : tuple of float
        The mean and the 95th percentile of the ECE over the draws (NaN for no samples).

    Examples
    --------
    >>> calibrated_ece_reference([1.0, 1.0, 0.0])  # certain outcomes: no sampling noise
    (0.0, 0.0)
    """
    confidence = np.asarray(confidence, dtype=np.float64).ravel()
    bins, n_bins = _confidence_bins(confidence, n_bins)
    if int(n_draws) != n_draws or n_draws < 1:
        raise ValueError(f"n_draws must be a positive integer, got {n_draws!r}")
    if not confidence.size:
        return float("nan"), float("nan")
    if not np.isfinite(confidence).all() or confidence.min() < 0 or confidence.max() > 1:
        raise ValueError("confidence must be finite and in [0, 1]")
    onehot = np.zeros((confidence.size, n_bins))
    onehot[np.arange(confidence.size), bins] = 1.0
    right = np.random.default_rng(seed).random((int(n_draws), confidence.size)) < confidence
    # per draw: sum_b |sum right - sum conf| / n, as binned_calibration_error
    errors = np.abs(right @ onehot - confidence @ onehot).sum(axis=1) / confidence.size
    return float(errors.mean()), float(np.quantile(errors, 0.95))


def _confidence_bins(confidence: np.ndarray, n_bins: int) -> tuple[np.ndarray, int]:
    # the bin of each confidence among n_bins equal-width (lo, hi] bins (a confidence on
    # an edge belongs to the bin below it, 0 to the first), and n_bins as an int
    if int(n_bins) != n_bins or n_bins < 1:
        raise ValueError(f"n_bins must be a positive integer, got {n_bins!r}")
    n_bins = int(n_bins)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    bins = np.clip(np.searchsorted(edges, confidence, side="left") - 1, 0, n_bins - 1)
    return bins, n_bins


def _as_labels(a: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 1:
        raise ValueError(f"{what} must be 1-D (n_points,), got shape {a.shape}")
    if a.dtype.kind == "f":
        if not np.isfinite(a).all() or (a != np.round(a)).any():
            raise ValueError(f"{what} must hold integer class indices")
    elif a.dtype.kind not in "iub" and a.size:
        raise ValueError(f"{what} must hold integer class indices, got dtype {a.dtype}")
    return a.astype(np.int64)


def _mean(values: np.ndarray) -> float:
    return float(values.mean()) if values.size else float("nan")


def _plain(value: object) -> object:
    value = value.item() if isinstance(value, np.generic) else value
    return None if isinstance(value, float) and math.isnan(value) else value
