"""Shared input checks of the public boundary of :mod:`segmentation`.

Every public function and estimator validates its arrays and parameters here, once,
and hands normalised arrays to the private kernels, which assume valid data. Errors
are ``ValueError`` (``TypeError`` for non-numeric input) whose message says what was
given, what was expected and how to fix it.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = [
    "check_points",
    "check_colors",
    "check_normals",
    "check_labels",
    "check_neighbors",
]


def _as_numeric(a: object, name: str) -> np.ndarray:
    arr = np.asarray(a)
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    return arr


def _check_rows(arr: np.ndarray, name: str, n_points: int | None, width: int = 3) -> None:
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(
            f"{name} must have shape (n_points, {width}), got {arr.shape}; "
            f"reshape it to (-1, {width})"
        )
    if n_points is not None and arr.shape[0] != n_points:
        raise ValueError(
            f"{name} has {arr.shape[0]} rows but xyz has {n_points}; give one row per point"
        )


def check_points(xyz: object, min_points: int = 1) -> np.ndarray:
    """Validate coordinates.

    Parameters
    ----------
    xyz : array-like of shape (n_points, 3)
        Coordinates (any unit; metres in this project).
    min_points : int, default=1
        Fewest points accepted.

    Returns
    -------
    ndarray of shape (n_points, 3), float64, C-contiguous

    Raises
    ------
    ValueError
        Wrong shape, fewer than ``min_points`` points, or NaN/inf coordinates.
    """
    arr = _as_numeric(xyz, "xyz")
    _check_rows(arr, "xyz", None)
    if arr.shape[0] < min_points:
        raise ValueError(
            f"xyz has {arr.shape[0]} points, need at least {min_points}"
            + ("; the cloud is empty" if arr.shape[0] == 0 else "")
        )
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        raise ValueError(
            f"xyz has {int((~finite).sum())} points with NaN/inf coordinates; "
            "drop them first, e.g. xyz[np.isfinite(xyz).all(axis=1)]"
        )
    return arr


def check_colors(rgb: object, n_points: int) -> np.ndarray:
    """Validate colours on the 0-255 scale.

    Parameters
    ----------
    rgb : array-like of shape (n_points, 3)
        RGB in 0-255 (uint8 or float). Floats that all lie in [0, 1] look like the
        Open3D convention; they are used as given and a ``UserWarning`` says to scale them.
    n_points : int
        Number of points of the cloud.

    Returns
    -------
    ndarray of shape (n_points, 3), float32, 0-255

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, or values outside [0, 255].
    """
    arr = _as_numeric(rgb, "rgb")
    _check_rows(arr, "rgb", n_points)
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    if not np.isfinite(arr).all():
        raise ValueError("rgb has NaN/inf values; colours must be finite numbers in 0-255")
    if arr.size and (arr.min() < 0 or arr.max() > 255):
        raise ValueError(
            f"rgb must lie in 0-255, got values in [{arr.min():g}, {arr.max():g}]; "
            "rescale it (e.g. np.clip(rgb, 0, 255))"
        )
    if arr.size and arr.max() <= 1.0 and np.issubdtype(np.asarray(rgb).dtype, np.floating):
        warnings.warn(
            "rgb values all lie in [0, 1]; thresholds are on the 0-255 scale, "
            "so pass rgb * 255 if these are Open3D-style colours",
            UserWarning,
            stacklevel=3,
        )
    return arr


def check_normals(normals: object, n_points: int) -> np.ndarray:
    """Validate normals and scale them to unit length.

    Parameters
    ----------
    normals : array-like of shape (n_points, 3)
        Normal vectors (sign-ambiguous; any non-zero length).
    n_points : int
        Number of points of the cloud.

    Returns
    -------
    ndarray of shape (n_points, 3), float32, unit rows

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, or zero-length rows.
    """
    arr = _as_numeric(normals, "normals")
    _check_rows(arr, "normals", n_points)
    arr = np.asarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise ValueError("normals has NaN/inf values; pass normals=None to estimate them")
    length = np.linalg.norm(arr, axis=1)
    if (length == 0).any():
        raise ValueError(
            f"normals has {int((length == 0).sum())} zero-length rows; "
            "pass normals=None to estimate them from the points"
        )
    return np.ascontiguousarray(arr / length[:, None], dtype=np.float32)


def check_labels(labels: object, n_points: int | None = None,
                 name: str = "labels") -> np.ndarray:
    """Validate per-point integer ids (-1 = none, e.g. unlabelled or unassigned).

    Parameters
    ----------
    labels : array-like of shape (n_points,)
        Integer ids >= -1 (integral floats are accepted).
    n_points : int, optional
        Required length; any length when None.
    name : str, default="labels"
        Name used in error messages.

    Returns
    -------
    ndarray of shape (n_points,), int64

    Raises
    ------
    ValueError
        Wrong shape, non-integral values or ids below -1.
    """
    arr = _as_numeric(labels, name)
    if arr.ndim != 1 or (n_points is not None and len(arr) != n_points):
        expected = "n_points" if n_points is None else n_points
        raise ValueError(f"{name} must have shape ({expected},), one id per point, "
                         f"got {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating) and (
        not np.isfinite(arr).all() or (arr != np.round(arr)).any()
    ):
        raise ValueError(f"{name} must hold integers (-1 = none), got non-integral values")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    if arr.size and arr.min() < -1:
        raise ValueError(f"{name} must be >= -1 (-1 = none), got minimum {arr.min()}")
    return arr


def check_neighbors(neighbors: object, n_points: int) -> np.ndarray:
    """Validate a k-NN index table (-1 = no neighbour).

    Parameters
    ----------
    neighbors : array-like of shape (n_points, k), integer
        Row ``i`` lists neighbour indices of point ``i`` (as returned by
        :func:`segmentation.knn`); -1 marks a missing neighbour.
    n_points : int
        Number of points.

    Returns
    -------
    ndarray of shape (n_points, k), int32

    Raises
    ------
    ValueError
        Wrong shape, non-integer dtype or indices outside [-1, n_points - 1].
    """
    arr = _as_numeric(neighbors, "neighbors")
    if arr.ndim != 2 or arr.shape[0] != n_points:
        raise ValueError(
            f"neighbors must have shape ({n_points}, k), got {arr.shape}; "
            "build it with segmentation.knn(xyz, k)"
        )
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"neighbors must be an integer index array, got dtype {arr.dtype}")
    if arr.size and (arr.min() < -1 or arr.max() >= n_points):
        raise ValueError(
            f"neighbors holds indices in [{arr.min()}, {arr.max()}], expected [-1, {n_points - 1}]"
        )
    return np.ascontiguousarray(arr, dtype=np.int32)
