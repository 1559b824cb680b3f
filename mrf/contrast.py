"""Contrast-sensitive edge weights: a GrabCut-style pairwise term beside [DetSMRF]'s gate.

[DetSMRF] penalises every label change between neighbouring segments alike (``w_ij = 1``)
unless their normals differ (the gate ``|<n_i, n_j>| > eta``). Object boundaries are
often also colour boundaries, and two segments that touch along a long boundary are
more likely one object than two that barely touch. The contrast factor of an edge is

.. math::

    c_{ij} \\propto b_{ij} \\cdot \\exp(-\\beta \\lVert c_i - c_j \\rVert^2)
    \\cdot |\\langle n_i, n_j \\rangle|, \\qquad
    \\beta = \\frac{1}{2 \\langle \\lVert c_i - c_j \\rVert^2 \\rangle}

with ``b_ij`` the contact count (shared boundary), ``c`` the mean segment colours and
``n`` the unit segment normals (Rother, Kolmogorov, Blake, "GrabCut", SIGGRAPH 2004,
choose ``beta`` from the mean squared colour difference over the graph's edges in the
same way). The factors are scaled to mean 1 over the edges, so ``lam`` keeps its
meaning; they are meant as the ``contact`` argument of :func:`mrf.pairwise_weights`,
which multiplies them by ``lam`` and the normal gate.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param
from mrf._validation import check_edges, check_vectors, check_weights


def contrast_beta(colors: ArrayLike, edges: ArrayLike) -> float:
    """GrabCut's ``beta = 1 / (2 <||c_i - c_j||^2>)`` over the edges of a graph.

    Parameters
    ----------
    colors : array-like of shape (n_nodes, 3), float
        Node colours (e.g. mean segment RGB, 0-255).
    edges : array-like of shape (n_edges, 2), int
        Node pairs.

    Returns
    -------
    float
        ``beta`` in 1 / colour-units²; 0 when there is no edge or every edge joins
        equal colours (the colour factor is then 1 everywhere).

    Examples
    --------
    >>> contrast_beta([[0, 0, 0], [3, 4, 0], [0, 0, 0]], [[0, 1], [0, 2]])
    0.04
    """
    colors = check_vectors(colors, "colors", "(n_nodes, 3)")
    edges = check_edges(edges, colors.shape[0])
    return _beta(_squared_difference(colors, edges))


def contrast_weights(edges: ArrayLike, colors: ArrayLike | None = None,
                     normals: ArrayLike | None = None, contact: ArrayLike | None = None,
                     beta: float | None = None) -> np.ndarray:
    """Relative edge weights from the boundary, the colour contrast and the normal angle.

    ``f_ij = b_ij * exp(-beta * ||c_i - c_j||^2) * |<n_i, n_j>|``, divided by its mean over
    the edges (module docstring). A factor whose input is not given is 1.

    Parameters
    ----------
    edges : array-like of shape (n_edges, 2), int
        Node pairs.
    colors : array-like of shape (n_nodes, 3), float, optional
        Node colours (mean segment RGB, 0-255); None: no colour term (clouds without
        colour).
    normals : array-like of shape (n_nodes, 3), float, optional
        Node normals, normalised here (a zero normal gives its edges factor 0); the
        absolute cosine is used because segment normals are sign-ambiguous.
    contact : array-like of shape (n_edges,), float >= 0, optional
        Shared-boundary sizes, e.g. :attr:`segmentation.Segmentation.contact`.
    beta : float >= 0, optional
        Colour contrast scale in 1 / colour-units²; default :func:`contrast_beta` of
        the graph.

    Returns
    -------
    factors : ndarray of shape (n_edges,), float64, >= 0
        Mean 1 (all zero when every raw factor is 0); pass as ``contact`` to
        :func:`mrf.pairwise_weights`.

    Raises
    ------
    ValueError
        If neither ``colors`` nor ``normals`` is given (the node count is unknown), on
        mismatched shapes, non-finite values, or a negative ``beta`` / contact.

    Examples
    --------
    >>> colors = [[0, 0, 0], [0, 0, 0], [30, 40, 0]]
    >>> contrast_weights([[0, 1], [1, 2]], colors).round(4)
    array([1.4621, 0.5379])
    """
    if colors is None and normals is None:
        raise ValueError("contrast_weights needs colors or normals (n_nodes, 3) to know the "
                         "nodes; pass at least one")
    n_nodes = None
    if colors is not None:
        colors = check_vectors(colors, "colors", "(n_nodes, 3)")
        n_nodes = colors.shape[0]
    if normals is not None:
        normals = check_vectors(normals, "normals", "(n_nodes, 3)")
        if n_nodes is not None and normals.shape[0] != n_nodes:
            raise ValueError(f"colors has {n_nodes} rows but normals has {normals.shape[0]}; "
                             "give one row per node in both")
        n_nodes = normals.shape[0]
    edges = check_edges(edges, n_nodes)
    factor = np.ones(edges.shape[0])
    if colors is not None:
        squared = _squared_difference(colors, edges)
        beta = _beta(squared) if beta is None else check_param(beta, "beta", numbers.Real, min_val=0)
        factor *= np.exp(-beta * squared)
    if normals is not None:
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        unit = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
        factor *= np.abs(np.einsum("ij,ij->i", unit[edges[:, 0]], unit[edges[:, 1]]))
    if contact is not None:
        factor *= check_weights(contact, edges.shape[0], name="contact")
    mean = factor.mean() if factor.size else 0.0
    return factor / mean if mean > 0 else np.zeros_like(factor)


def _squared_difference(colors: np.ndarray, edges: np.ndarray) -> np.ndarray:
    # inputs validated by the caller
    diff = colors[edges[:, 0]] - colors[edges[:, 1]]
    return np.einsum("ij,ij->i", diff, diff)


def _beta(squared: np.ndarray) -> float:
    mean = float(squared.mean()) if squared.size else 0.0
    return 1.0 / (2.0 * mean) if mean > 0 else 0.0
