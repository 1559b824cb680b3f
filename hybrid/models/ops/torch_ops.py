"""Pure-torch backend (any device, CUDA included): batched FPS, ``cdist``/``topk`` neighbours.

Neighbour searches run under ``torch.no_grad`` (indices only); gradients flow through
:func:`group`. Inputs are validated by the public functions of :mod:`hybrid.models.ops`.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from hybrid.models.ops._common import finish_ball_query, group, weighted_gather_sum

__all__ = ["ball_query", "farthest_point_sample", "group", "knn", "weighted_gather_sum"]

#: Largest (centres x points) distance block per batch element held at once; larger
#: queries are split over the centres, so memory stays bounded for any S.
BLOCK_ELEMENTS = 1 << 24


@torch.no_grad()
def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor) -> torch.Tensor:
    """Batched exact FPS: one vectorised distance update per sample (B x N each)."""
    b, n, _ = xyz.shape
    out = torch.empty(b, npoint, dtype=torch.long, device=xyz.device)
    nearest = torch.full((b, n), float("inf"), dtype=xyz.dtype, device=xyz.device)
    rows = torch.arange(b, device=xyz.device)
    far = start.to(xyz.device)
    for i in range(npoint):
        out[:, i] = far
        d = (xyz - xyz[rows, far].unsqueeze(1)).square_().sum(-1)
        torch.minimum(nearest, d, out=nearest)
        far = nearest.argmax(-1)
    return out


@torch.no_grad()
def _nearest(xyz: torch.Tensor, centers: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Distances and indices (B, S, k) of the k nearest points, ascending."""
    step = max(1, BLOCK_ELEMENTS // xyz.shape[1])
    parts = [torch.cdist(centers[:, s:s + step], xyz, compute_mode="donot_use_mm_for_euclid_dist")
             .topk(k, dim=-1, largest=False, sorted=True)
             for s in range(0, centers.shape[1], step)]
    return torch.cat([p.values for p in parts], 1), torch.cat([p.indices for p in parts], 1)


def ball_query(xyz: torch.Tensor, centers: torch.Tensor, radii: Sequence[float],
               nsamples: Sequence[int]) -> list[torch.Tensor]:
    """One top-k search (k = largest nsample) answers every scale."""
    dist, idx = _nearest(xyz, centers, min(max(nsamples), xyz.shape[1]))
    return finish_ball_query(dist, idx, radii, nsamples)


def knn(xyz: torch.Tensor, centers: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, S, k) of the k nearest points of ``xyz`` to every centre, nearest first."""
    return _nearest(xyz, centers, k)[1]
