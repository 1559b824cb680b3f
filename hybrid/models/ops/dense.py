"""Reference backend reproducing the common public pure-PyTorch PointNet++ port.

For benchmarking only (``hybrid.models.ops.use_backend("dense")``): the same algorithms
as the public port, so the speed of our backends can be compared against it in one run.

* FPS: a Python loop of masked updates (the public port's ``farthest_point_sample``).
* Ball query: a dense (B, S, N) matrix of squared distances per radius
  (``-2 a.b + |a|^2 + |b|^2``), a full sort of N indices per centre, the first
  ``nsample`` **by index order** (the public port's convention; our ``cpu``/``torch`` backends
  take the nearest ones), padded with the first hit.
* k-NN for interpolation: the same dense distances and a full sort.
* Grouping: advanced indexing with a repeated batch-index tensor.

Two repairs keep it inside the contract's shapes: ``nsample > N`` is padded (the public port
returns only N columns) and an empty ball yields the nearest point (the public port returns
the out-of-range index N).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

__all__ = ["ball_query", "farthest_point_sample", "group", "knn", "weighted_gather_sum"]


def square_distance(src: torch.Tensor, dst: torch.Tensor) -> torch.Tensor:
    """Dense squared distances (B, N, M) between ``src`` (B, N, 3) and ``dst`` (B, M, 3)."""
    b, n, _ = src.shape
    m = dst.shape[1]
    dist = -2 * torch.matmul(src, dst.permute(0, 2, 1))
    dist += torch.sum(src**2, -1).view(b, n, 1)
    dist += torch.sum(dst**2, -1).view(b, 1, m)
    return dist


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    """The public port's FPS loop (with a given start instead of its ``torch.randint``)."""
    device = xyz.device
    b, n, _ = xyz.shape
    centroids = torch.zeros(b, npoint, dtype=torch.long, device=device)
    distance = torch.ones(b, n, device=device) * 1e10
    farthest = start.to(device)
    batch_indices = torch.arange(b, dtype=torch.long, device=device)
    for i in range(npoint):
        centroids[:, i] = farthest
        centroid = xyz[batch_indices, farthest, :].view(b, 1, 3)
        dist = torch.sum((xyz - centroid) ** 2, -1)
        mask = dist < distance
        distance[mask] = dist[mask]
        farthest = torch.max(distance, -1)[1]
    return centroids


def _query_ball_point(radius: float, nsample: int, xyz: torch.Tensor,
                      new_xyz: torch.Tensor) -> torch.Tensor:
    b, n, _ = xyz.shape
    s = new_xyz.shape[1]
    group_idx = torch.arange(n, dtype=torch.long, device=xyz.device).view(1, 1, n).repeat([b, s, 1])
    sqrdists = square_distance(new_xyz, xyz)
    group_idx[sqrdists > radius**2] = n
    group_idx = group_idx.sort(dim=-1)[0][:, :, :nsample]
    empty = group_idx[:, :, 0] == n
    group_idx[:, :, 0] = torch.where(empty, sqrdists.argmin(-1), group_idx[:, :, 0])
    if nsample > n:
        group_idx = torch.cat([group_idx, group_idx.new_full((b, s, nsample - n), n)], -1)
    group_first = group_idx[:, :, 0].view(b, s, 1).repeat([1, 1, nsample])
    mask = group_idx == n
    group_idx[mask] = group_first[mask]
    return group_idx


def ball_query(xyz: torch.Tensor, centers: torch.Tensor, radii: Sequence[float],
               nsamples: Sequence[int]) -> list[torch.Tensor]:
    """The public port's ``query_ball_point`` once per scale (distances recomputed each time)."""
    return [_query_ball_point(r, k, xyz, centers) for r, k in zip(radii, nsamples, strict=True)]


def knn(xyz: torch.Tensor, centers: torch.Tensor, k: int) -> torch.Tensor:
    """The public port's 3-NN step: dense distances, full sort, first ``k``."""
    return square_distance(centers, xyz).sort(dim=-1)[1][:, :, :k]


def group(features: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """The public port's ``index_points``: ``features[batch_indices, idx, :]``."""
    b = features.shape[0]
    view_shape = [b] + [1] * (idx.dim() - 1)
    repeat_shape = [1] + list(idx.shape[1:])
    batch_indices = torch.arange(b, dtype=torch.long, device=features.device)
    return features[batch_indices.view(view_shape).repeat(repeat_shape), idx, :]


def weighted_gather_sum(features: torch.Tensor, idx: torch.Tensor,
                        weight: torch.Tensor) -> torch.Tensor:
    """The public port's interpolation sum: gather (B, N, k, C), multiply by the weights, sum."""
    return torch.sum(group(features, idx) * weight.unsqueeze(-1), dim=2)
