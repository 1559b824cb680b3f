"""Sparse-point filter (step 1 of [DetSMRF]'s Algorithm 1) and its density-aware radius.

A point is *sparse* when fewer than ``min_neighbors`` other points lie within
``radius`` of it, i.e. when its ``min_neighbors``-th nearest other point is farther
than ``radius``. The paper removes points with fewer than 40 neighbours within 1 cm,
which suits dense RGB-D fusion (~13 points/cm^2: a full 1 cm disc holds ~41 points),
but deletes most points of an S3DIS-like scan (~1 point/cm^2). The density-aware
radius of :func:`auto_sparse_radius` removes only points whose local density is far
below the cloud's typical density, whatever the sampling.
"""

from __future__ import annotations

import numbers

import numpy as np

from estimator_base import check_param
from segmentation._validation import check_points
from segmentation.neighbors import _INCLUSIVE, _build_tree, _knn_table

__all__ = ["sparse_filter", "auto_sparse_radius", "AUTO_RADIUS_FACTOR"]

#: ``auto`` radius = this factor x the median distance to the ``min_neighbors``-th
#: neighbour. On a surface the neighbour count grows with r^2, so a point is removed
#: only where its local density is below 1 / 10^2 of the median density: isolated
#: stray points go, while edges (1/2 density), corners (1/4) and the far, grazing parts
#: of a scan stay. Scanned rooms vary a lot in density: on the synthetic rooms a
#: factor of 3 removes 2-8 % of (real surface) points, 10 removes under 0.1 %.
AUTO_RADIUS_FACTOR = 10.0


def sparse_filter(xyz: np.ndarray, min_neighbors: int, radius: float) -> np.ndarray:
    """Mask of the points that have at least ``min_neighbors`` others within ``radius``.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates, metres.
    min_neighbors : int
        Neighbours required (the point itself not counted); 0 keeps every point.
        Paper ([DetSMRF]): 40.
    radius : float
        Ball radius in the units of ``xyz``, inclusive. Paper: 0.01 (1 cm).

    Returns
    -------
    ndarray of shape (n_points,), bool
        True for points that are kept.

    Examples
    --------
    >>> import numpy as np
    >>> xyz = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [5, 5, 5]])
    >>> sparse_filter(xyz, 1, 0.1).tolist()
    [True, True, True, False]
    """
    points = check_points(xyz)
    min_neighbors = check_param(min_neighbors, "min_neighbors", numbers.Integral, min_val=0)
    radius = check_param(radius, "radius", numbers.Real, min_val=0.0)
    if min_neighbors == 0:
        return np.ones(len(points), bool)
    if min_neighbors >= len(points):
        return np.zeros(len(points), bool)
    return _within(_neighbor_distance(points, min_neighbors), radius)


def auto_sparse_radius(xyz: np.ndarray, min_neighbors: int,
                       factor: float = AUTO_RADIUS_FACTOR) -> float:
    """Density-aware radius for :func:`sparse_filter`.

    ``radius = factor * median_i d_i``, where ``d_i`` is the distance from point ``i``
    to its ``min_neighbors``-th nearest other point. Points whose local density is
    below ``1 / factor**2`` of the median density are then removed.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates.
    min_neighbors : int
        The filter's neighbour count (>= 1, < n_points).
    factor : float, default=10.0
        Multiple of the typical neighbour distance.

    Returns
    -------
    float
        The radius, in the units of ``xyz`` (0.0 when most points coincide).
    """
    points = check_points(xyz)
    min_neighbors = check_param(min_neighbors, "min_neighbors", numbers.Integral, min_val=1)
    if min_neighbors >= len(points):
        raise ValueError(
            f"min_neighbors={min_neighbors} needs more than {min_neighbors} points, "
            f"the cloud has {len(points)}; lower it"
        )
    factor = check_param(factor, "factor", numbers.Real, min_val=0.0)
    return _auto_radius(_neighbor_distance(points, min_neighbors), factor)


def _neighbor_distance(points: np.ndarray, min_neighbors: int) -> np.ndarray:
    # distance of every point to its min_neighbors-th nearest other point
    pts32 = points.astype(np.float32)
    return _knn_table(pts32, min_neighbors + 1, _build_tree(pts32), dist_column=min_neighbors)[0]


def _auto_radius(kth: np.ndarray, factor: float) -> float:
    # kth: the min_neighbors-th neighbour distance of every point
    return factor * float(np.median(kth))


def _within(kth: np.ndarray, radius: float) -> np.ndarray:
    # kept: the min_neighbors-th other point lies within radius (inclusive)
    return kth <= radius * _INCLUSIVE
