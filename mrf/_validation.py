"""Shared input checks for the public functions of :mod:`mrf`.

Every public entry point validates its arguments once, here, and passes normalised
arrays (C-contiguous, fixed dtypes) to private functions that assume valid data.
Messages say what was given, what was expected and how to fix it.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param


def _as_array(value: ArrayLike, name: str, dtype: type, shape: str, ndim: int,
              trailing: int | None = None) -> np.ndarray:
    # shape: the expected shape as written in messages, e.g. "(n_edges, 2)"
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise ValueError(f"{name} could not be read as an array ({exc}); pass a numpy array") from exc
    if array.ndim != ndim or (trailing is not None and array.shape[-1] != trailing):
        raise ValueError(f"{name} must have shape {shape}, got shape {array.shape}; "
                         f"reshape it before calling")
    if dtype is np.int64:
        if array.size and not np.issubdtype(array.dtype, np.integer):
            if not np.issubdtype(array.dtype, np.floating) or not np.all(array == np.round(array)):
                raise ValueError(f"{name} must hold integers, got dtype {array.dtype} with "
                                 f"non-integer values; cast it with .astype(int)")
        return np.ascontiguousarray(array, dtype=np.int64)
    if array.size and not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise ValueError(f"{name} must be numeric, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=dtype)


def _check_finite(array: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.isfinite(array)))
        raise ValueError(f"{name} has {bad} NaN or infinite value(s); replace them (e.g. floor "
                         f"probabilities before taking logs) before calling")


def check_unary(unary: ArrayLike) -> np.ndarray:
    """Return ``unary`` as a finite float64 array of shape (n_nodes, n_labels).

    Raises
    ------
    ValueError
        If the array is not 2-d, has no node or no label, or holds NaN/inf.
    """
    unary = _as_array(unary, "unary", np.float64, "(n_nodes, n_labels)", 2)
    if unary.shape[0] == 0 or unary.shape[1] == 0:
        raise ValueError(f"unary must have at least one node and one label, got shape "
                         f"{unary.shape}")
    _check_finite(unary, "unary")
    return unary


def check_edges(edges: ArrayLike, n_nodes: int) -> np.ndarray:
    """Return ``edges`` as an int64 array of shape (n_edges, 2) indexing ``n_nodes`` nodes.

    An empty edge list may be given as ``np.empty((0, 2))`` or ``[]``.

    Raises
    ------
    ValueError
        If the shape is wrong, an index is outside ``[0, n_nodes)`` or an edge joins a
        node to itself.
    """
    edges = np.asarray(edges)
    if edges.size == 0:
        edges = edges.reshape(0, 2)
    edges = _as_array(edges, "edges", np.int64, "(n_edges, 2)", 2, trailing=2)
    if edges.size:
        low, high = int(edges.min()), int(edges.max())
        if low < 0 or high >= n_nodes:
            raise ValueError(f"edges index nodes in [{low}, {high}] but there are {n_nodes} "
                             f"nodes (valid indices 0..{n_nodes - 1}); check the edge list "
                             f"against the unary rows")
        loops = np.flatnonzero(edges[:, 0] == edges[:, 1])
        if loops.size:
            raise ValueError(f"edges has {loops.size} self-loop(s), first at row {loops[0]} "
                             f"({edges[loops[0]].tolist()}); drop rows with i == j")
    return edges


def check_weights(weights: ArrayLike, n_edges: int, name: str = "weights") -> np.ndarray:
    """Return ``weights`` as a finite, non-negative float64 array of shape (n_edges,).

    Raises
    ------
    ValueError
        If the length differs from the number of edges, or a value is NaN, inf or
        negative (Potts graph cuts need ``w >= 0``).
    """
    weights = np.asarray(weights)
    if weights.size == 0:
        weights = weights.reshape(0)
    weights = _as_array(weights, name, np.float64, "(n_edges,)", 1)
    if weights.shape[0] != n_edges:
        raise ValueError(f"{name} has {weights.shape[0]} values but there are {n_edges} edges; "
                         f"give one value per edge row")
    _check_finite(weights, name)
    if weights.size and weights.min() < 0:
        raise ValueError(f"{name} must be >= 0 (a metric Potts term), got minimum "
                         f"{weights.min():g}; clip or shift them")
    return weights


def check_graph(unary: ArrayLike, edges: ArrayLike, weights: ArrayLike
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate an MRF ``(unary, edges, weights)`` and return normalised arrays.

    Returns
    -------
    unary : ndarray of shape (n_nodes, n_labels), float64
    edges : ndarray of shape (n_edges, 2), int64
    weights : ndarray of shape (n_edges,), float64
    """
    unary = check_unary(unary)
    edges = check_edges(edges, unary.shape[0])
    weights = check_weights(weights, edges.shape[0])
    return unary, edges, weights


def check_labels(labels: ArrayLike, n_nodes: int, n_labels: int, name: str = "labels"
                 ) -> np.ndarray:
    """Return a labeling as int64 of shape (n_nodes,) with values in ``[0, n_labels)``."""
    labels = _as_array(labels, name, np.int64, "(n_nodes,)", 1)
    if labels.shape[0] != n_nodes:
        raise ValueError(f"{name} has {labels.shape[0]} entries but the graph has {n_nodes} "
                         f"nodes; give one label per node")
    if labels.size and (labels.min() < 0 or labels.max() >= n_labels):
        raise ValueError(f"{name} must lie in [0, {n_labels - 1}], got values in "
                         f"[{labels.min()}, {labels.max()}]")
    return labels


def check_coords(coords: ArrayLike) -> np.ndarray:
    """Return integer voxel coordinates as int64 of shape (n_voxels, 3)."""
    coords = np.asarray(coords)
    if coords.size == 0:
        coords = coords.reshape(0, 3)
    return _as_array(coords, "coords", np.int64, "(n_voxels, 3)", 2, trailing=3)


def check_vectors(values: ArrayLike, name: str, shape: str = "(n_points, 3)") -> np.ndarray:
    """Return 3-d points or normals as a finite float64 array of ``shape`` (n, 3)."""
    values = _as_array(values, name, np.float64, shape, 2, trailing=3)
    _check_finite(values, name)
    return values


def check_probs(probs: ArrayLike, n_points: int | None = None) -> np.ndarray:
    """Return per-point class probabilities as float64 of shape (n_points, n_classes).

    Values must be finite and in [0, 1] (rows need not sum to 1).
    """
    probs = _as_array(probs, "probs", np.float64, "(n_points, n_classes)", 2)
    if probs.shape[1] == 0:
        raise ValueError("probs must have at least one class column, got shape "
                         f"{probs.shape}")
    if n_points is not None and probs.shape[0] != n_points:
        raise ValueError(f"probs has {probs.shape[0]} rows but there are {n_points} points; "
                         f"give one row per point")
    _check_finite(probs, "probs")
    if probs.size and (probs.min() < 0 or probs.max() > 1 + 1e-6):
        raise ValueError(f"probs must be probabilities in [0, 1], got values in "
                         f"[{probs.min():g}, {probs.max():g}]; apply a softmax to logits first")
    return probs


def check_segment_ids(segment_ids: ArrayLike, n_points: int, n_segments: int | None = None
                      ) -> tuple[np.ndarray, int]:
    """Return per-point segment ids (int64, shape (n_points,), -1 = ignored) and the count.

    The number of segments is ``n_segments`` when given, else ``max id + 1``.
    """
    ids = _as_array(segment_ids, "segment_ids", np.int64, "(n_points,)", 1)
    if ids.shape[0] != n_points:
        raise ValueError(f"segment_ids has {ids.shape[0]} entries but probs has {n_points} "
                         f"rows; give one id per point")
    if ids.size and ids.min() < -1:
        raise ValueError(f"segment_ids must be >= 0, or -1 for ignored points, got minimum "
                         f"{ids.min()}")
    top = int(ids.max()) + 1 if ids.size else 0
    if n_segments is None:
        if top == 0:
            raise ValueError("segment_ids has no segment (all points are -1 or there are no "
                             "points); pass n_segments to get empty segments")
        return ids, top
    n_segments = check_param(n_segments, "n_segments", numbers.Integral, min_val=1)
    if top > n_segments:
        raise ValueError(f"segment_ids go up to {top - 1} but n_segments is {n_segments}; "
                         f"raise n_segments to at least {top}")
    return ids, n_segments
