"""Oversegmentation quality against ground-truth labels.

All metrics look only at points that are both labelled (``labels >= 0``) and assigned
to a segment (``point_segment >= 0``); report the share of points the sparse filter
removed separately (:func:`evaluate_segmentation` does).

* **ASA** (achievable segmentation accuracy): every segment takes its majority label;
  the fraction of points that are then right. The ceiling of any labeling that is
  constant per segment -- what the segment MRF can reach at best.
* **Under-segmentation error** (Neubert & Protzel 2012, the "corrected" form):
  ``UE = 1/N sum_g sum_{s: s meets g} min(|s & g|, |s - g|)``, in [0, 1); 0 when
  every segment lies inside one label region.
* **Boundary recall / precision** on the (undirected) k-NN graph with 1-hop tolerance:
  a point is a true boundary point when a graph edge joins it to a point of another
  label, a predicted boundary point when one joins it to another segment. Recall =
  share of true boundary points that are, or are adjacent to, a predicted boundary
  point; precision = share of predicted boundary points that are, or are adjacent to,
  a true one.
"""

from __future__ import annotations

import numbers

import numpy as np
from scipy.sparse import coo_matrix

from estimator_base import check_param
from segmentation._validation import check_labels, check_points
from segmentation.graph import _unique_sorted
from segmentation.neighbors import knn

__all__ = [
    "achievable_segmentation_accuracy",
    "undersegmentation_error",
    "boundary_recall_precision",
    "segment_count",
    "evaluate_segmentation",
]


def _checked_pair(point_segment: object, labels: object) -> tuple[np.ndarray, np.ndarray]:
    seg = check_labels(point_segment, name="point_segment")
    lab = check_labels(labels, len(seg), "labels")
    return seg, lab


def _contingency(seg: np.ndarray, lab: np.ndarray) -> np.ndarray | None:
    # (segments x labels) overlap counts over points used by the metrics; None if none
    used = (seg >= 0) & (lab >= 0)
    if not used.any():
        return None
    s, g = seg[used], lab[used]  # ids need not be compact: empty rows/columns are harmless
    return coo_matrix((np.ones(len(s), np.int64), (s, g))).tocsr()


def achievable_segmentation_accuracy(point_segment: np.ndarray, labels: np.ndarray) -> float:
    """ASA: share of points right when each segment takes its majority label.

    Parameters
    ----------
    point_segment : ndarray of shape (n_points,), integer
        Segment per point, -1 = unassigned (ignored).
    labels : ndarray of shape (n_points,), integer
        Ground-truth label per point, -1 = unlabelled (ignored).

    Returns
    -------
    float
        In (0, 1]; NaN when no point is both labelled and assigned.

    Examples
    --------
    >>> achievable_segmentation_accuracy([0, 0, 0, 1], [2, 2, 5, 5])
    0.75
    """
    return _asa(_contingency(*_checked_pair(point_segment, labels)))


def _asa(table: np.ndarray | None) -> float:
    if table is None:
        return float("nan")
    return float(table.max(axis=1).sum() / table.sum())


def undersegmentation_error(point_segment: np.ndarray, labels: np.ndarray) -> float:
    """Under-segmentation error, Neubert & Protzel's corrected form.

    Parameters
    ----------
    point_segment, labels : ndarray of shape (n_points,), integer
        As in :func:`achievable_segmentation_accuracy`.

    Returns
    -------
    float
        ``1/N sum_g sum_s min(|s & g|, |s - g|)`` over overlapping (segment, label)
        pairs; NaN when no point is both labelled and assigned.

    Examples
    --------
    >>> undersegmentation_error([0, 0, 0, 1], [2, 2, 5, 5])  # (min(2, 1) + min(1, 2)) / 4
    0.5
    """
    return _ue(_contingency(*_checked_pair(point_segment, labels)))


def _ue(table: np.ndarray | None) -> float:
    if table is None:
        return float("nan")
    coo = table.tocoo()
    sizes = np.asarray(table.sum(axis=1)).ravel()
    inside = coo.data
    outside = sizes[coo.row] - inside
    return float(np.minimum(inside, outside).sum() / sizes.sum())


def boundary_recall_precision(xyz: np.ndarray, point_segment: np.ndarray, labels: np.ndarray,
                              k: int = 10) -> tuple[float, float]:
    """Boundary recall and precision on the undirected k-NN graph, 1-hop tolerance.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates.
    point_segment, labels : ndarray of shape (n_points,), integer
        As in :func:`achievable_segmentation_accuracy`; points ignored there are left
        out of the graph.
    k : int, default=10
        Neighbours per point (besides itself).

    Returns
    -------
    recall, precision : float
        NaN where there is no true (recall) or no predicted (precision) boundary.

    Raises
    ------
    ValueError
        Bad arrays, or fewer than ``k + 1`` usable points.
    """
    seg, lab = _checked_pair(point_segment, labels)
    return _boundary(xyz, seg, lab, k)


def _boundary(xyz: np.ndarray, seg: np.ndarray, lab: np.ndarray, k: int) -> tuple[float, float]:
    # seg and lab validated; xyz and k checked here
    points = check_points(xyz)
    if len(points) != len(seg):
        raise ValueError(f"xyz has {len(points)} rows but point_segment has {len(seg)}")
    k = check_param(k, "k", numbers.Integral, min_val=1)
    used = (seg >= 0) & (lab >= 0)
    if used.sum() <= k:
        raise ValueError(
            f"only {int(used.sum())} points are labelled and assigned, need more than k={k}; "
            "lower k"
        )
    points, seg, lab = points[used], seg[used], lab[used]
    _, nbr = knn(points, k, include_self=False)
    src = np.repeat(np.arange(len(points)), k)
    dst = nbr.ravel().astype(np.int64)
    true_b = _touching(src, dst, lab[src] != lab[dst], len(points))
    pred_b = _touching(src, dst, seg[src] != seg[dst], len(points))
    near_pred = pred_b | _touching(src, dst, pred_b[src] | pred_b[dst], len(points))
    near_true = true_b | _touching(src, dst, true_b[src] | true_b[dst], len(points))
    recall = near_pred[true_b].mean() if true_b.any() else np.nan
    precision = near_true[pred_b].mean() if pred_b.any() else np.nan
    return float(recall), float(precision)


def _touching(src: np.ndarray, dst: np.ndarray, on: np.ndarray, n: int) -> np.ndarray:
    # points at either end of the graph edges (src, dst) where ``on`` holds
    out = np.zeros(n, bool)
    out[src[on]] = True
    out[dst[on]] = True
    return out


def segment_count(point_segment: np.ndarray) -> int:
    """Number of distinct segments (ids >= 0)."""
    return _count(check_labels(point_segment, name="point_segment"))


def _count(seg: np.ndarray) -> int:
    return int(len(_unique_sorted(seg[seg >= 0])))


def evaluate_segmentation(point_segment: np.ndarray, labels: np.ndarray,
                          xyz: np.ndarray | None = None, k: int = 10) -> dict[str, float]:
    """All metrics in one dict.

    Parameters
    ----------
    point_segment, labels : ndarray of shape (n_points,), integer
        As in :func:`achievable_segmentation_accuracy`.
    xyz : ndarray of shape (n_points, 3), optional
        Needed for boundary recall/precision (left out without it).
    k : int, default=10
        Neighbours of the boundary graph.

    Returns
    -------
    dict
        ``asa``, ``undersegmentation_error``, ``segments``, ``assigned_fraction``
        (share of points in a segment), ``segments_per_point``, and with ``xyz``
        ``boundary_recall`` and ``boundary_precision``.
    """
    seg, lab = _checked_pair(point_segment, labels)
    n_seg = _count(seg)
    table = _contingency(seg, lab)
    out = {
        "asa": _asa(table),
        "undersegmentation_error": _ue(table),
        "segments": n_seg,
        "assigned_fraction": float((seg >= 0).mean()) if len(seg) else float("nan"),
        "segments_per_point": n_seg / len(seg) if len(seg) else float("nan"),
    }
    if xyz is not None:
        out["boundary_recall"], out["boundary_precision"] = _boundary(xyz, seg, lab, k)
    return out
