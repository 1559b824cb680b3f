"""CPU backend: ``fpsample`` farthest point sampling and scipy ``cKDTree`` neighbours.

Neighbour indices are computed off the autograd graph (NumPy); gradients flow only
through :func:`group`, as the contract in :mod:`hybrid.models.ops` says. Inputs are
validated by the public functions of :mod:`hybrid.models.ops`.
"""

from __future__ import annotations

from collections.abc import Sequence

import fpsample
import numpy as np
import torch
from scipy.spatial import cKDTree

from hybrid.models.ops._common import finish_ball_query, group

__all__ = ["ball_query", "farthest_point_sample", "group", "knn"]


def _numpy(xyz: torch.Tensor) -> np.ndarray:
    return xyz.detach().numpy()


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    """Exact FPS per cloud with ``fpsample.fps_sampling`` (vanilla, not the bucket variant,
    whose ``start_idx`` is not the first sample); ``start`` (B,) int64 holds the first index."""
    pts = _numpy(xyz).astype(np.float32, copy=False)
    out = np.stack([fpsample.fps_sampling(pts[b], npoint, start_idx=int(s))
                    for b, s in enumerate(start.tolist())])
    return torch.from_numpy(out.astype(np.int64))


def _query(tree: cKDTree, centers: np.ndarray, k: int,
           bound: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """k nearest within ``bound`` (missing: index n, distance inf), on torch's thread count."""
    dist, idx = tree.query(centers, k=k, distance_upper_bound=bound,
                           workers=torch.get_num_threads())
    return dist.reshape(len(centers), k), idx.reshape(len(centers), k)


def ball_query(xyz: torch.Tensor, centers: torch.Tensor, radii: Sequence[float],
               nsamples: Sequence[int]) -> list[torch.Tensor]:
    """One bounded k-NN query per cloud (k = largest nsample, bound = largest radius)
    answers every scale; centres with no point inside the bound get their nearest point."""
    pts, ctr = _numpy(xyz), _numpy(centers)
    k = min(max(nsamples), pts.shape[1])
    # a hair above the largest radius so the tree never prunes a point lying on it
    bound = max(radii) * (1 + 1e-6) + 1e-12
    dists, idxs = [], []
    for b in range(len(pts)):
        tree = cKDTree(pts[b])
        dist, idx = _query(tree, ctr[b], k, bound)
        empty = np.flatnonzero(idx[:, 0] == len(pts[b]))
        if empty.size:
            dist[empty, :1], idx[empty, :1] = _query(tree, ctr[b][empty], 1)
        dists.append(dist)
        idxs.append(idx)
    return finish_ball_query(torch.from_numpy(np.stack(dists)),
                             torch.from_numpy(np.stack(idxs).astype(np.int64)), radii, nsamples)


def knn(xyz: torch.Tensor, centers: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, S, k) of the k nearest points of ``xyz`` to every centre, nearest first."""
    pts, ctr = _numpy(xyz), _numpy(centers)
    idx = np.stack([_query(cKDTree(pts[b]), ctr[b], k)[1] for b in range(len(pts))])
    return torch.from_numpy(idx.astype(np.int64))
