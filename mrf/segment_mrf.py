"""DetS3DMRF of seed 001: an MRF whose nodes are segments of an oversegmentation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mrf._validation import check_vectors
from mrf.energy import pairwise_weights, unary_from_point_probs
from mrf.result import MRFResult
from mrf.solvers import solve


def labels_to_points(node_labels: np.ndarray, node_ids: np.ndarray) -> np.ndarray:
    """Give every point its node's label; points with node id ``-1`` get ``-1``.

    ``node_ids`` must be validated ids in ``[-1, len(node_labels))``.
    """
    return np.where(node_ids >= 0, node_labels[node_ids], -1)


class SegmentMRF:
    """Segment-level Potts MRF with the normal gate (seed 001, DetS3DMRF).

    Unaries are the negative log geometric-mean likelihoods of each segment's points
    (:func:`mrf.unary_from_point_probs`), pairwise weights are
    ``lam * c_ij * [|<n_i, n_j>| > eta]`` (:func:`mrf.pairwise_weights`), and the energy is
    minimised by :func:`mrf.solve`.

    Parameters
    ----------
    lam : float, default=0.5
        Smoothing constant ``lambda`` (seed 001).
    eta : float, default=0.8
        Normal gate threshold on ``|<n_i, n_j>|`` (seed 001).
    floor : float, default=1e-6
        Probability floor before the log.
    method : str, default="expansion"
        Solver name in :data:`mrf.SOLVERS`.
    max_cycles : int, default=100
        Most solver cycles.

    Attributes
    ----------
    unary_ : ndarray of shape (n_segments, n_classes)
    weights_ : ndarray of shape (n_edges,)
    result_ : MRFResult
        Segment labels, energies per cycle, time.
    labels_ : ndarray of shape (n_segments,), int64
    point_labels_ : ndarray of shape (n_points,), int64 (-1 for points without segment)

    Examples
    --------
    >>> probs = np.array([[0.9, 0.1], [0.8, 0.2], [0.4, 0.6], [0.45, 0.55]])
    >>> normals = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    >>> mrf = SegmentMRF(lam=1.0).fit(probs, [0, 0, 1, 1], [[0, 1]], normals)
    >>> mrf.point_labels_.tolist()
    [0, 0, 0, 0]
    """

    def __init__(self, *, lam: float = 0.5, eta: float = 0.8, floor: float = 1e-6,
                 method: str = "expansion", max_cycles: int = 100) -> None:
        self.lam = lam
        self.eta = eta
        self.floor = floor
        self.method = method
        self.max_cycles = max_cycles

    def fit(self, probs: ArrayLike, segment_ids: ArrayLike, edges: ArrayLike,
            normals: ArrayLike, contact: ArrayLike | None = None) -> SegmentMRF:
        """Label the segments.

        Parameters
        ----------
        probs : array-like of shape (n_points, n_classes), float in [0, 1]
        segment_ids : array-like of shape (n_points,), int (-1 = ignored point)
        edges : array-like of shape (n_edges, 2), int
            Segment adjacency.
        normals : array-like of shape (n_segments, 3), float
            Segment normals; their count fixes the number of segments.
        contact : array-like of shape (n_edges,), optional
            Contact counts for weighted edges (normalised to mean 1).

        Returns
        -------
        self
        """
        normals = check_vectors(normals, "normals", "(n_segments, 3)")
        self.unary_ = unary_from_point_probs(probs, segment_ids, self.floor,
                                             num_segments=normals.shape[0])
        self.weights_ = pairwise_weights(normals, edges, self.lam, self.eta, contact)
        self.result_ = solve(self.unary_, edges, self.weights_, self.method,
                             max_cycles=self.max_cycles)
        self.labels_ = self.result_.labels
        self.point_labels_ = labels_to_points(self.labels_, np.asarray(segment_ids, np.int64))
        return self

    def fit_predict(self, probs: ArrayLike, segment_ids: ArrayLike, edges: ArrayLike,
                    normals: ArrayLike, contact: ArrayLike | None = None) -> np.ndarray:
        """:meth:`fit`, then return ``point_labels_``."""
        return self.fit(probs, segment_ids, edges, normals, contact).point_labels_


def segment_mrf(probs: ArrayLike, segment_ids: ArrayLike, edges: ArrayLike, normals: ArrayLike,
                contact: ArrayLike | None = None, **params) -> tuple[np.ndarray, MRFResult]:
    """Functional :class:`SegmentMRF`: returns ``(point_labels, result)``.

    ``params`` are :class:`SegmentMRF`'s (``lam``, ``eta``, ``floor``, ``method``,
    ``max_cycles``).
    """
    model = SegmentMRF(**params).fit(probs, segment_ids, edges, normals, contact)
    return model.point_labels_, model.result_
