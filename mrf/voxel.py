"""Det3DMRF, the voxel-MRF baseline of [DetSMRF] (after Lai et al., ICRA 2012).

Points are binned into a regular voxel grid; every occupied voxel is a node whose
unary is the negative log geometric-mean likelihood of its points, neighbouring
occupied voxels (6- or 26-neighbourhood) are joined by plain Potts edges of weight
``lam``, and the voxel labels are copied back to the points. Unlike the segment MRF
there is no normal gate: voxels do not follow object boundaries.
"""

from __future__ import annotations

import itertools
import numbers

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param
from mrf._estimator import PottsEstimator, labels_to_points
from mrf._validation import check_coords, check_probs, check_vectors
from mrf.energy import unary_from_point_probs
from mrf.result import MRFLabeling
from mrf.solvers import solve

#: Neighbourhood name -> half of its offsets (the other half is the reverse direction).
_HALF_OFFSETS = {
    6: np.eye(3, dtype=np.int64)[::-1],
    26: np.array([d for d in itertools.product((-1, 0, 1), repeat=3)
                  if d > (0, 0, 0)], dtype=np.int64),
}


def _check_connectivity(connectivity: int) -> int:
    if connectivity not in _HALF_OFFSETS:
        raise ValueError(f"connectivity must be one of {sorted(_HALF_OFFSETS)} (face or "
                         f"face+edge+corner neighbours), got {connectivity!r}")
    return int(connectivity)


def voxelize(xyz: ArrayLike, voxel_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Bin points into voxels of edge ``voxel_size``.

    Parameters
    ----------
    xyz : array-like of shape (n_points, 3), float, metres
    voxel_size : float
        Voxel edge length (metres), > 0. The grid starts at the cloud's minimum corner.

    Returns
    -------
    voxel_ids : ndarray of shape (n_points,), int64
        Voxel of every point, in ``[0, n_voxels)``.
    coords : ndarray of shape (n_voxels, 3), int64
        Integer grid coordinates of the occupied voxels, in lexicographic order.

    Examples
    --------
    >>> ids, coords = voxelize([[0.0, 0, 0], [0.05, 0, 0], [0.15, 0, 0]], 0.1)
    >>> ids.tolist(), coords.tolist()
    ([0, 0, 1], [[0, 0, 0], [1, 0, 0]])
    """
    xyz = check_vectors(xyz, "xyz")
    voxel_size = check_param(voxel_size, "voxel_size", numbers.Real, min_val=0,
                             include_boundaries="neither")
    if xyz.shape[0] == 0:
        raise ValueError("xyz has no points; voxelize needs at least one")
    grid = np.floor((xyz - xyz.min(axis=0)) / voxel_size).astype(np.int64)
    keys, dims = _encode(grid)
    unique, voxel_ids = np.unique(keys, return_inverse=True)
    return voxel_ids.reshape(-1), _decode(unique, dims)


def _encode(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # coords >= 0; one cell of padding on every side keeps neighbour offsets from wrapping
    dims = coords.max(axis=0) + 3
    shifted = coords + 1
    return (shifted[:, 0] * dims[1] + shifted[:, 1]) * dims[2] + shifted[:, 2], dims


def _decode(keys: np.ndarray, dims: np.ndarray) -> np.ndarray:
    z = keys % dims[2]
    y = (keys // dims[2]) % dims[1]
    x = keys // (dims[1] * dims[2])
    return np.stack([x, y, z], axis=1) - 1


def voxel_edges(coords: ArrayLike, connectivity: int = 6) -> np.ndarray:
    """Edges between occupied voxels that are neighbours on the grid.

    Parameters
    ----------
    coords : array-like of shape (n_voxels, 3), int
        Distinct integer grid coordinates (any order, any sign).
    connectivity : {6, 26}, default=6
        Face neighbours only, or face, edge and corner neighbours.

    Returns
    -------
    edges : ndarray of shape (n_edges, 2), int64
        Each neighbouring pair once, as indices into ``coords``.

    Examples
    --------
    >>> voxel_edges([[0, 0, 0], [1, 0, 0], [1, 1, 0]], connectivity=26).tolist()
    [[0, 1], [0, 2], [1, 2]]
    """
    coords = check_coords(coords)
    connectivity = _check_connectivity(connectivity)
    if coords.shape[0] == 0:
        return np.zeros((0, 2), np.int64)
    keys, dims = _encode(coords - coords.min(axis=0))
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    if np.any(sorted_keys[1:] == sorted_keys[:-1]):
        raise ValueError("coords has repeated voxels; pass each occupied voxel once "
                         "(see voxelize)")
    pairs = []
    for offset in _HALF_OFFSETS[connectivity]:  # at most 13 offsets
        target = keys + (offset[0] * dims[1] + offset[1]) * dims[2] + offset[2]
        slot = np.minimum(np.searchsorted(sorted_keys, target), sorted_keys.size - 1)
        found = sorted_keys[slot] == target
        pairs.append(np.stack([np.flatnonzero(found), order[slot[found]]], axis=1))
    edges = np.concatenate(pairs)
    edges.sort(axis=1)
    return edges[np.lexsort((edges[:, 1], edges[:, 0]))]


class VoxelMRF(PottsEstimator):
    """Voxel-grid Potts MRF on point probabilities ([DetSMRF]'s Det3DMRF baseline).

    Parameters
    ----------
    voxel_size : float, default=0.05
        Voxel edge in metres (> 0).
    connectivity : {6, 26}, default=6
        Grid neighbourhood.
    lam : float, default=0.5
        Potts weight of every voxel edge (>= 0).
    floor : float, default=1e-6
        Probability floor before the log, in (0, 1].
    method : str, default="expansion"
        Solver name in :data:`mrf.SOLVERS`.
    max_cycles : int, default=100
        Most solver cycles (>= 1).

    Attributes
    ----------
    voxel_ids_ : ndarray of shape (n_points,), int64
    coords_ : ndarray of shape (n_voxels, 3), int64
    edges_ : ndarray of shape (n_edges, 2), int64
    unary_ : ndarray of shape (n_voxels, n_classes)
    result_ : MRFResult
    labels_ : ndarray of shape (n_voxels,), int64
    point_labels_ : ndarray of shape (n_points,), int64

    Examples
    --------
    >>> xyz = [[0.0, 0, 0], [0.01, 0, 0], [0.12, 0, 0]]
    >>> probs = [[0.9, 0.1], [0.8, 0.2], [0.45, 0.55]]
    >>> VoxelMRF(voxel_size=0.1, lam=1.0).fit(probs, xyz).point_labels_.tolist()
    [0, 0, 0]
    """

    def __init__(self, *, voxel_size: float = 0.05, connectivity: int = 6, lam: float = 0.5,
                 floor: float = 1e-6, method: str = "expansion", max_cycles: int = 100) -> None:
        self.voxel_size = voxel_size
        self.connectivity = connectivity
        self.lam = lam
        self.floor = floor
        self.method = method
        self.max_cycles = max_cycles

    def _validate_params(self) -> dict:
        params = super()._validate_params()
        params["connectivity"] = _check_connectivity(params["connectivity"])
        return params

    def fit(self, probs: ArrayLike, xyz: ArrayLike) -> VoxelMRF:
        """Voxelise ``xyz``, solve the voxel MRF on ``probs`` and label every point.

        Parameters
        ----------
        probs : array-like of shape (n_points, n_classes), float in [0, 1]
        xyz : array-like of shape (n_points, 3), float, metres

        Returns
        -------
        self
        """
        params = self._validate_params()
        xyz = check_vectors(xyz, "xyz")
        probs = check_probs(probs, xyz.shape[0])
        self.voxel_ids_, self.coords_ = voxelize(xyz, params["voxel_size"])
        self.edges_ = voxel_edges(self.coords_, params["connectivity"])
        self.unary_ = unary_from_point_probs(probs, self.voxel_ids_, params["floor"],
                                             n_segments=self.coords_.shape[0])
        self.result_ = solve(self.unary_, self.edges_,
                             np.full(self.edges_.shape[0], params["lam"]), params["method"],
                             max_cycles=params["max_cycles"])
        self.labels_ = self.result_.labels
        self.point_labels_ = labels_to_points(self.labels_, self.voxel_ids_)
        return self


def voxel_mrf(probs: ArrayLike, xyz: ArrayLike, **params: object) -> MRFLabeling:
    """Functional :class:`VoxelMRF`: ``MRFLabeling(point_labels, result)``.

    ``params`` are :class:`VoxelMRF`'s (``voxel_size``, ``connectivity``, ``lam``,
    ``floor``, ``method``, ``max_cycles``).
    """
    model = VoxelMRF(**params).fit(probs, xyz)
    return MRFLabeling(model.point_labels_, model.result_)
