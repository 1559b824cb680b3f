"""DetS3DMRF of [DetSMRF]: an MRF whose nodes are segments of an oversegmentation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mrf._estimator import PottsEstimator, labels_to_points
from mrf._validation import check_vectors
from mrf.energy import pairwise_weights, unary_from_point_probs
from mrf.result import MRFLabeling
from mrf.solvers import solve


class SegmentMRF(PottsEstimator):
    """Segment-level Potts MRF with the normal gate ([DetSMRF], DetS3DMRF).

    Unaries are the negative log geometric-mean likelihoods of each segment's points
    (:func:`mrf.unary_from_point_probs`), pairwise weights are
    ``lam * c_ij * [|<n_i, n_j>| > eta]`` (:func:`mrf.pairwise_weights`), and the energy is
    minimised by :func:`mrf.solve`.

    Parameters
    ----------
    lam : float, default=0.5
        Smoothing constant ``lambda`` ([DetSMRF]), >= 0.
    eta : float, default=0.8
        Normal gate threshold on ``|<n_i, n_j>|`` ([DetSMRF]), in [0, 1].
    floor : float, default=1e-6
        Probability floor before the log, in (0, 1].
    method : str, default="expansion"
        Solver name in :data:`mrf.SOLVERS`.
    max_cycles : int, default=100
        Most solver cycles (>= 1).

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
    >>> model = SegmentMRF(lam=1.0).fit(probs, [0, 0, 1, 1], [[0, 1]], normals)
    >>> model.point_labels_.tolist()
    [0, 0, 0, 0]
    >>> model
    SegmentMRF(lam=1.0)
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
        params = self._validate_params()
        normals = check_vectors(normals, "normals", "(n_segments, 3)")
        self.unary_ = unary_from_point_probs(probs, segment_ids, params["floor"],
                                             n_segments=normals.shape[0])
        self.weights_ = pairwise_weights(normals, edges, params["lam"], params["eta"], contact)
        self.result_ = solve(self.unary_, edges, self.weights_, params["method"],
                             max_cycles=params["max_cycles"])
        self.labels_ = self.result_.labels
        self.point_labels_ = labels_to_points(self.labels_, np.asarray(segment_ids, np.int64))
        return self


def segment_mrf(probs: ArrayLike, segment_ids: ArrayLike, edges: ArrayLike, normals: ArrayLike,
                contact: ArrayLike | None = None, **params: object) -> MRFLabeling:
    """Functional :class:`SegmentMRF`: ``MRFLabeling(point_labels, result)``.

    ``params`` are :class:`SegmentMRF`'s (``lam``, ``eta``, ``floor``, ``method``,
    ``max_cycles``).
    """
    model = SegmentMRF(**params).fit(probs, segment_ids, edges, normals, contact)
    return MRFLabeling(model.point_labels_, model.result_)
