"""Energy terms of the segment MRF ([DetSMRF], eqs. 1, 6-8).

.. math::

    E(y) = \\sum_v U_{v, y_v} + \\sum_{(i, j)} w_{ij} [y_i \\ne y_j]

with the data term ``U`` the negative log of the geometric-mean likelihood of a
segment's points and the pairwise weights ``w_ij = lam * c_ij * [|<n_i, n_j>| > eta]``.
"""

from __future__ import annotations

import logging
import numbers

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param
from mrf._validation import (
    check_edges,
    check_graph,
    check_labels,
    check_probs,
    check_segment_ids,
    check_vectors,
    check_weights,
)

logger = logging.getLogger(__name__)


def unary_from_point_probs(probs: ArrayLike, segment_ids: ArrayLike, floor: float = 1e-6,
                           n_segments: int | None = None) -> np.ndarray:
    """Per-segment data costs from per-point class probabilities (geometric mean).

    ``U[v, c] = -(1 / |Omega_v|) * sum_{x in Omega_v} log(max(p(c | x), floor))``, i.e. the
    negative log of the geometric-mean likelihood of [DetSMRF], eq. (6).

    Parameters
    ----------
    probs : array-like of shape (n_points, n_classes), float in [0, 1]
        Per-point class probabilities (rows need not be normalised).
    segment_ids : array-like of shape (n_points,), int
        Segment of every point; ``-1`` marks points to ignore (e.g. filtered outliers).
    floor : float, default=1e-6
        Probabilities are clipped to at least ``floor`` before the log, so a single
        zero cannot make a cost infinite. Must lie in (0, 1].
    n_segments : int, optional
        Number of segments ``V``; default ``max(segment_ids) + 1``. Segments without
        points get a zero row (no preference among labels).

    Returns
    -------
    unary : ndarray of shape (V, n_classes), float64, >= 0

    Examples
    --------
    >>> p = np.array([[0.5, 0.5], [0.125, 0.875], [1.0, 0.0]])
    >>> unary_from_point_probs(p, [0, 0, 1], floor=0.25).round(4)
    array([[1.0397, 0.4133],
           [0.    , 1.3863]])
    """
    probs = check_probs(probs)
    ids, n_segments = check_segment_ids(segment_ids, probs.shape[0], n_segments)
    floor = check_param(floor, "floor", numbers.Real, min_val=0, max_val=1,
                        include_boundaries="right")
    keep = ids >= 0
    ids = ids[keep]
    log_p = np.log(np.maximum(probs[keep], floor))
    counts = np.bincount(ids, minlength=n_segments).astype(np.float64)
    sums = np.stack([np.bincount(ids, weights=log_p[:, c], minlength=n_segments)
                     for c in range(probs.shape[1])], axis=1)
    empty = counts == 0
    if empty.any():
        logger.debug("%d of %d segments have no points; their unary rows are zero",
                     int(empty.sum()), n_segments)
    return 0.0 - sums / np.maximum(counts, 1.0)[:, None]  # 0.0 - x: no -0.0 in empty rows


def pairwise_weights(normals: ArrayLike, edges: ArrayLike, lam: float = 0.5, eta: float = 0.8,
                     contact: ArrayLike | None = None) -> np.ndarray:
    """Potts weights with [DetSMRF]'s normal gate: ``lam * c_ij * [|<n_i, n_j>| > eta]``.

    Label changes are expected at sharp edges, so neighbouring segments whose normals
    differ (``|cos| <= eta``) pay no penalty for different labels. Normals are
    sign-ambiguous, hence the absolute value; they are normalised to unit length here
    (a zero normal, e.g. of a segment too small to estimate one, gates every penalty off).

    Parameters
    ----------
    normals : array-like of shape (n_nodes, 3), float
        Node (segment) normals.
    edges : array-like of shape (n_edges, 2), int
        Node pairs.
    lam : float, default=0.5
        Smoothing constant ``lambda`` (>= 0).
    eta : float, default=0.8
        Gate threshold on ``|<n_i, n_j>|``, in [0, 1]; 1 gates every edge off, and a
        negative value is not accepted.
    contact : array-like of shape (n_edges,), optional
        Contact counts (e.g. number of point pairs across the boundary). When given,
        ``c_ij = contact_ij / mean(contact)`` so the mean weight stays 1 and ``lam``
        keeps its meaning; when absent (or all zero) ``c_ij = 1`` resp. 0.

    Returns
    -------
    weights : ndarray of shape (n_edges,), float64, >= 0

    Examples
    --------
    >>> n = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0]])
    >>> pairwise_weights(n, [[0, 1], [0, 2]])
    array([0.5, 0. ])
    """
    normals = check_vectors(normals, "normals", "(n_nodes, 3)")
    edges = check_edges(edges, normals.shape[0])
    lam = check_param(lam, "lam", numbers.Real, min_val=0)
    eta = check_param(eta, "eta", numbers.Real, min_val=0, max_val=1)  # a threshold on |cos|
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    unit = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    cosine = np.abs(np.einsum("ij,ij->i", unit[edges[:, 0]], unit[edges[:, 1]]))
    weights = np.where(cosine > eta, lam, 0.0)
    if contact is not None:
        contact = check_weights(contact, edges.shape[0], name="contact")
        mean = contact.mean() if contact.size else 0.0
        weights *= contact / mean if mean > 0 else 0.0
    return weights


def energy(labels: ArrayLike, unary: ArrayLike, edges: ArrayLike, weights: ArrayLike) -> float:
    """Energy ``sum_v U[v, y_v] + sum_(i,j) w_ij [y_i != y_j]`` of a labeling.

    Parameters
    ----------
    labels : array-like of shape (n_nodes,), int in [0, n_labels)
    unary : array-like of shape (n_nodes, n_labels), float
    edges : array-like of shape (n_edges, 2), int
    weights : array-like of shape (n_edges,), float >= 0

    Returns
    -------
    float

    Examples
    --------
    >>> energy([0, 1], [[0.0, 1.0], [2.0, 0.0]], [[0, 1]], [0.5])
    0.5
    """
    unary, edges, weights = check_graph(unary, edges, weights)
    labels = check_labels(labels, *unary.shape)
    return _energy(labels, unary, edges, weights)


def _energy(labels: np.ndarray, unary: np.ndarray, edges: np.ndarray, weights: np.ndarray
            ) -> float:
    # inputs already validated by the caller
    data = unary[np.arange(unary.shape[0]), labels].sum()
    cut = weights[labels[edges[:, 0]] != labels[edges[:, 1]]].sum()
    return float(data + cut)
