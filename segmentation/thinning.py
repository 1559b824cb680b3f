"""Voxel-grid thinning of very large clouds before region growing (``voxel_size``).

Above a few million points a room scan is sampled far finer than its range noise (a
4M-point synthetic office has a 3.8 mm median spacing against 5 mm of noise). There a
15-point neighbourhood spans about 1 cm, its normals are mostly noise, growth stops at
once (60 % of the points start a region of their own) and merging, not growing, does
the work, while the k-NN table outgrows the caches. PCL users put a ``VoxelGrid`` in
front of region growing for the same reason. Here every occupied cell of a grid from
the cloud's minimum corner becomes one representative point (mean position, mean
colour); the representatives are segmented and every point takes its cell's segment,
so the output is still per point.

``auto`` (``voxel_size=None``) thins only clouds of more than :data:`AUTO_MAX_POINTS`
points, with the cell that brings them back to about that many representatives. The
scanned surface area is estimated from a random sample of ``m`` points: with ``r`` the
median distance to the 8th nearest other point of the sample, the sample has about
``8 / (pi r^2)`` points per square metre, so the area is ``A = pi r^2 m / 8`` and a cell
of ``sqrt(A / AUTO_MAX_POINTS)`` would leave about that many occupied cells. Range noise
thickens the surfaces, obliquely crossed cells count more, so more cells are occupied
(2.5M for the 4M-point office): :func:`thin_to` then widens the cell once by
``sqrt(cells / AUTO_MAX_POINTS)`` and thins again. Clouds up to that size are segmented
point by point.
"""

from __future__ import annotations

import math

import numpy as np
from pykdtree.kdtree import KDTree

__all__ = ["voxel_thin", "thin_to", "auto_voxel_size", "AUTO_MAX_POINTS"]

#: Clouds with more points are thinned by ``auto``, to about this many representatives.
AUTO_MAX_POINTS = 1_500_000

#: Points sampled, and the neighbour rank used, to estimate the surface area.
_SPACING_SAMPLE = 100_000
_AREA_K = 8


def auto_voxel_size(xyz: np.ndarray, max_points: int = AUTO_MAX_POINTS, seed: int = 0
                    ) -> float:
    """The grid cell (metres) that thins a cloud to about ``max_points`` points; 0 when
    the cloud has at most ``max_points`` points (no thinning).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates, metres (finite).
    max_points : int, default=AUTO_MAX_POINTS
    seed : int, default=0
        Seed of the spacing sample (the result is deterministic).

    Returns
    -------
    float
        ``sqrt(A / max_points)`` with the surface area ``A`` estimated from a sample of
        the cloud (module docstring).

    Examples
    --------
    >>> plane = np.c_[np.random.default_rng(0).random((10_000, 2)), np.zeros(10_000)]
    >>> auto_voxel_size(plane, max_points=20_000)  # 10k points: no thinning
    0.0
    >>> round(auto_voxel_size(plane, max_points=2500), 3)  # 1 m^2 in 2500 cells of ~2 cm
    0.02
    """
    n = len(xyz)
    if n <= max_points:
        return 0.0
    m = min(n, _SPACING_SAMPLE)
    sample = np.asarray(xyz[np.random.default_rng(seed).choice(n, m, replace=False)],
                        np.float32)
    radius = float(np.median(KDTree(sample).query(sample, k=_AREA_K + 1)[0][:, _AREA_K]))
    area = math.pi * radius**2 * m / _AREA_K
    return round(math.sqrt(area / max_points), 6)


def voxel_thin(xyz: np.ndarray, voxel_size: float,
               rgb: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None,
                                                       np.ndarray]:
    """One representative per occupied grid cell.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3)
        Coordinates, metres (finite).
    voxel_size : float
        Cell edge, metres (> 0); the grid starts at the cloud's minimum corner.
    rgb : ndarray of shape (n_points, 3), optional
        Colours 0-255.

    Returns
    -------
    cell_of_point : ndarray of shape (n_points,), int64
        Representative of every point; cells are numbered in increasing (x, y, z) key
        order.
    cell_xyz : ndarray of shape (n_cells, 3), float64
        Mean position of each cell's points.
    cell_rgb : ndarray of shape (n_cells, 3), float32, or None
        Mean colour of each cell's points.
    cell_size : ndarray of shape (n_cells,), int64
        Points per cell.

    Examples
    --------
    >>> xyz = np.array([[0.0, 0, 0], [0.004, 0, 0], [0.012, 0, 0]])
    >>> cell, centre, _, size = voxel_thin(xyz, 0.01)
    >>> cell.tolist(), centre[:, 0].round(3).tolist(), size.tolist()
    ([0, 0, 1], [0.002, 0.012], [2, 1])
    """
    if not voxel_size > 0:
        raise ValueError(f"voxel_size must be > 0 metres, got {voxel_size}")
    points = np.asarray(xyz, np.float64)
    cells = np.floor((points - points.min(axis=0)) / voxel_size).astype(np.int64)
    dims = cells.max(axis=0) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) >= 2.0**62:
        raise ValueError(f"voxel_size={voxel_size} m is too small for a cloud of this extent "
                         f"({int(dims[0])} x {int(dims[1])} x {int(dims[2])} cells)")
    keys = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
    _, cell_of_point, cell_size = np.unique(keys, return_inverse=True, return_counts=True)
    cell_of_point = cell_of_point.reshape(-1)

    def mean(values: np.ndarray) -> np.ndarray:
        return np.stack([np.bincount(cell_of_point, weights=values[:, c],
                                     minlength=len(cell_size)) for c in range(3)],
                        axis=1) / cell_size[:, None]

    cell_rgb = None if rgb is None else mean(np.asarray(rgb, np.float64)).astype(np.float32)
    return cell_of_point.astype(np.int64), mean(points), cell_rgb, cell_size.astype(np.int64)


def thin_to(xyz: np.ndarray, max_points: int = AUTO_MAX_POINTS, rgb: np.ndarray | None = None
            ) -> tuple[float, tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray] | None]:
    """Thin a cloud to about ``max_points`` cells (``voxel_size=None`` of the ``auto``
    preset); clouds of at most ``max_points`` points are left alone.

    Starts from :func:`auto_voxel_size`; when that leaves more than 1.2 x ``max_points``
    cells, the cell grows once by ``sqrt(cells / max_points)`` (cell counts fall as the
    square of the size on surfaces).

    Returns
    -------
    voxel_size : float
        The cell used, metres; 0 when not thinned.
    thinned : tuple or None
        :func:`voxel_thin`'s result, None when not thinned.

    Examples
    --------
    >>> plane = np.c_[np.random.default_rng(0).random((10_000, 2)), np.zeros(10_000)]
    >>> size, (cell, centre, _, count) = thin_to(plane, max_points=2500)
    >>> round(size, 3), 2000 < len(centre) <= 3000, int(count.sum())
    (0.02, True, 10000)
    >>> thin_to(plane)  # under the cap
    (0.0, None)
    """
    size = auto_voxel_size(xyz, max_points)
    if size == 0:
        return 0.0, None
    thinned = voxel_thin(xyz, size, rgb)
    cells = len(thinned[3])
    if cells > 1.2 * max_points:
        size = round(size * math.sqrt(cells / max_points), 6)
        thinned = voxel_thin(xyz, size, rgb)
    return size, thinned
