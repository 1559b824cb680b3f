"""CPU backend: numba farthest point sampling and scipy ``cKDTree`` neighbours.

The clouds of a batch are split over the kernel threads
(:func:`hybrid.models.ops._threads.for_each_item`); each cloud's sampling and queries
run single-threaded, since a multi-worker ``cKDTree`` query starts Python threads on
every call, which cost more than these queries (a few ms each) take.

Neighbour indices are computed off the autograd graph (NumPy); gradients flow only
through :func:`group`, as the contract in :mod:`hybrid.models.ops` says. Inputs are
validated by the public functions of :mod:`hybrid.models.ops`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np
import torch
from scipy.spatial import cKDTree

from hybrid.models.ops._common import finish_ball_query, group, weighted_gather_sum
from hybrid.models.ops._threads import for_each_item

__all__ = ["ball_query", "farthest_point_sample", "group", "knn", "weighted_gather_sum"]


def _numpy(xyz: torch.Tensor) -> np.ndarray:
    return xyz.detach().numpy()


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _nearer(x, y, z, nearest, cx, cy, cz):
    """nearest = min(nearest, squared distance to (cx, cy, cz)), float32 as torch's FPS."""
    for j in range(x.shape[0]):
        dx, dy, dz = x[j] - cx, y[j] - cy, z[j] - cz
        nearest[j] = min(dx * dx + dy * dy + dz * dz, nearest[j])


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _int_max(bits):
    best = bits[0]
    for j in range(1, bits.shape[0]):
        v = bits[j]
        best = v if v > best else best
    return best


@numba.njit(cache=True, nogil=True, boundscheck=False)
def _fps(xyz, start, out):
    """out[i] = the i-th FPS sample of ``xyz`` (n, 3) float32, out[0] = start.

    The farthest point is the first index of the largest ``nearest`` distance; the
    maximum is taken over the distances' int32 bit patterns (monotone for floats >= 0),
    an integer reduction that vectorises where a float max with NaN rules does not.
    """
    x, y, z = xyz[:, 0].copy(), xyz[:, 1].copy(), xyz[:, 2].copy()
    nearest = np.full(xyz.shape[0], np.inf, np.float32)
    bits = nearest.view(np.int32)
    far = start
    for i in range(out.shape[0]):
        out[i] = far
        _nearer(x, y, z, nearest, x[far], y[far], z[far])
        best = _int_max(bits)
        for j in range(bits.shape[0]):
            if bits[j] == best:
                far = j
                break


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    """Exact FPS per cloud in float32 (ties: lowest index, as the ``torch`` backend);
    ``start`` (B,) int64 holds the first index."""
    pts = _numpy(xyz).astype(np.float32, copy=False)
    out = np.empty((len(pts), npoint), np.int64)
    starts = start.tolist()
    for_each_item(len(pts), lambda b: _fps(pts[b], starts[b], out[b]))
    return torch.from_numpy(out)


def _query(tree: cKDTree, centers: np.ndarray, k: int,
           bound: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """k nearest within ``bound`` (missing: index n, distance inf), single-threaded."""
    dist, idx = tree.query(centers, k=k, distance_upper_bound=bound)
    return dist.reshape(len(centers), k), idx.reshape(len(centers), k)


def ball_query(xyz: torch.Tensor, centers: torch.Tensor, radii: Sequence[float],
               nsamples: Sequence[int]) -> list[torch.Tensor]:
    """One bounded k-NN query per cloud (k = largest nsample, bound = largest radius)
    answers every scale; centres with no point inside the bound get their nearest point."""
    pts, ctr = _numpy(xyz), _numpy(centers)
    k = min(max(nsamples), pts.shape[1])
    # a hair above the largest radius so the tree never prunes a point lying on it
    bound = max(radii) * (1 + 1e-6) + 1e-12
    dists, idxs = [None] * len(pts), [None] * len(pts)

    def one(b: int) -> None:
        tree = cKDTree(pts[b])
        dist, idx = _query(tree, ctr[b], k, bound)
        empty = np.flatnonzero(idx[:, 0] == len(pts[b]))
        if empty.size:
            dist[empty, :1], idx[empty, :1] = _query(tree, ctr[b][empty], 1)
        dists[b], idxs[b] = dist, idx

    for_each_item(len(pts), one)
    return finish_ball_query(torch.from_numpy(np.stack(dists)),
                             torch.from_numpy(np.stack(idxs).astype(np.int64)), radii, nsamples)


def knn(xyz: torch.Tensor, centers: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, S, k) of the k nearest points of ``xyz`` to every centre, nearest first."""
    pts, ctr = _numpy(xyz), _numpy(centers)
    idx = [None] * len(pts)

    def one(b: int) -> None:
        idx[b] = _query(cKDTree(pts[b]), ctr[b], k)[1]

    for_each_item(len(pts), one)
    idx = np.stack(idx)
    return torch.from_numpy(idx.astype(np.int64))
