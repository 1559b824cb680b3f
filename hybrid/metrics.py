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
    y_true: np.ndarray, y_pred: np.ndarray, num_classes: int, ignore_index: int = -1
) -> np.ndarray:
    """Count (truth, prediction) pairs.

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_points,), int
        Class indices in ``[0, num_classes)``.
    num_classes : int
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
        On different lengths, non-integer labels, ``num_classes < 1`` or labels outside
        ``[0, num_classes)`` (after removing ``ignore_index`` from the truth).

    Examples
    --------
    >>> confusion_matrix([0, 0, 1, -1], [0, 1, 1, 0], num_classes=2)
    array([[1, 1],
           [0, 1]])
    """
    y_true = _as_labels(y_true, "y_true")
    y_pred = _as_labels(y_pred, "y_pred")
    if y_true.shape != y_pred.shape:
        raise ValueError(f"y_true and y_pred must have the same length, got {len(y_true)} "
                         f"and {len(y_pred)}")
    num_classes = check_number(num_classes, "num_classes", numbers.Integral, min_val=1)
    keep = y_true != ignore_index
    y_true, y_pred = y_true[keep], y_pred[keep]
    for what, labels in (("y_true", y_true), ("y_pred", y_pred)):
        if labels.size and (labels.min() < 0 or labels.max() >= num_classes):
            raise ValueError(
                f"{what} holds labels in [{labels.min()}, {labels.max()}] but num_classes="
                f"{num_classes} allows [0, {num_classes - 1}]; map them or set ignore_index"
            )
    counts = np.bincount(y_true * num_classes + y_pred, minlength=num_classes * num_classes)
    return counts.reshape(num_classes, num_classes).astype(np.int64)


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
