"""Pieces shared by the backends: input checks of the public ops (raising ``InputError``)
and the gather, weighted gather-sum and ball-query finishing used by ``cpu`` and
``torch`` on validated inputs."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import torch
import torch.nn.functional as F

from hybrid.errors import InputError


def check_points(name: str, t: object, batch: int | None = None, width: int | None = 3,
                  device: torch.device | None = None) -> torch.Tensor:
    """Check a (B, n, width) floating tensor with n >= 1 (optionally its batch and device)."""
    if not isinstance(t, torch.Tensor):
        raise InputError(f"{name} must be a torch.Tensor, got {type(t).__name__}")
    if t.dim() != 3 or (width is not None and t.shape[-1] != width):
        want = f"(B, n, {width})" if width is not None else "(B, n, C)"
        raise InputError(f"{name} must have shape {want}, got {tuple(t.shape)}")
    if not t.is_floating_point():
        raise InputError(f"{name} must be a floating-point tensor, got {t.dtype}")
    if t.shape[1] == 0:
        raise InputError(f"{name} has no points (shape {tuple(t.shape)})")
    if batch is not None and t.shape[0] != batch:
        raise InputError(f"{name} has batch size {t.shape[0]}, expected {batch} like the points")
    if device is not None and t.device != device:
        raise InputError(f"{name} is on {t.device} but the points are on {device}; move both "
                         "to one device")
    return t


def check_count(name: str, value: object, high: int | None = None) -> int:
    """Check a positive int, at most ``high`` points when given."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{name} must be a positive int, got {value!r}")
    if high is not None and value > high:
        raise InputError(f"{name}={value} exceeds the {high} points available; use "
                         f"min({name}, n_points)")
    return value


def check_index(features: torch.Tensor, idx: object) -> torch.Tensor:
    """Check ``features`` (B, N, C) and ``idx`` (B, ...) int64 with values in [0, N)."""
    check_points("features", features, width=None)
    if not isinstance(idx, torch.Tensor) or idx.dtype != torch.long or idx.dim() < 2:
        got = (f"{idx.dtype} tensor of shape {tuple(idx.shape)}" if isinstance(idx, torch.Tensor)
               else type(idx).__name__)
        raise InputError(f"idx must be an int64 tensor of shape (B, ...), got {got}")
    if idx.shape[0] != features.shape[0] or idx.device != features.device:
        raise InputError(f"idx (batch {idx.shape[0]}, on {idx.device}) must match features "
                         f"(batch {features.shape[0]}, on {features.device})")
    if idx.numel():
        low, high = torch.aminmax(idx)
        if low < 0 or high >= features.shape[1]:
            raise InputError(f"idx values must lie in [0, {features.shape[1]}), got "
                             f"[{int(low)}, {int(high)}]")
    return idx


def check_radii(radii: object, nsamples: object) -> tuple[list[float], list[int]]:
    """Check matching lists of positive finite radii and positive sample counts."""
    radii, nsamples = list(radii), list(nsamples)
    if not radii or len(radii) != len(nsamples):
        raise InputError(f"need one nsample per radius, got radii={radii} nsamples={nsamples}")
    if not all(isinstance(r, numbers.Real) and not isinstance(r, bool) and 0 < r < math.inf
               for r in radii):
        raise InputError(f"radii must be positive finite numbers, got {radii}")
    return [float(r) for r in radii], [check_count("nsample", k) for k in nsamples]


def group(features: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Gather rows of ``features`` (B, N, C) at ``idx`` (B, ...) into (B, ..., C).

    One ``index_select`` on the flattened (B*N, C) table with batch offsets folded into
    the indices: its backward is a single ``index_add_``, far cheaper on CPU than the
    advanced-indexing backward of the public port.
    """
    b, n, c = features.shape
    offsets = torch.arange(b, device=idx.device).mul_(n).view((b,) + (1,) * (idx.dim() - 1))
    flat = (idx + offsets).reshape(-1)
    return features.reshape(b * n, c).index_select(0, flat).view(*idx.shape, c)


def weighted_gather_sum(features: torch.Tensor, idx: torch.Tensor,
                        weight: torch.Tensor) -> torch.Tensor:
    """``sum_k weight[b, n, k] * features[b, idx[b, n, k]]``: (B, N, C) from ``features``
    (B, S, C) and ``idx``/``weight`` (B, N, k), differentiable in ``features``.

    One ``embedding_bag`` (sum mode, per-sample weights) over the flattened (B*S, C)
    table: no (B, N, k, C) gather is built, and the backward is one weighted scatter
    instead of a batched GEMM of B*N tiny matrices.
    """
    b, s, c = features.shape
    flat = (idx + torch.arange(b, device=idx.device).mul_(s).view(b, 1, 1)).view(-1, idx.shape[-1])
    return F.embedding_bag(flat, features.reshape(b * s, c), mode="sum",
                           per_sample_weights=weight.reshape(flat.shape)).view(b, -1, c)


def finish_ball_query(dist: torch.Tensor, idx: torch.Tensor, radii: Sequence[float],
                      nsamples: Sequence[int]) -> list[torch.Tensor]:
    """Turn a distance-sorted k-NN answer into one ball-query answer per scale.

    Parameters
    ----------
    dist, idx : Tensor of shape (B, S, K)
        Distances (ascending along the last axis; ``inf`` for missing entries) and
        indices of the K nearest points of every centre. Column 0 must be a valid
        index (the nearest point) even when it lies outside every radius.
    radii, nsamples : sequences of equal length
        Radius and sample count of every scale; ``nsample`` may exceed K.

    Returns
    -------
    list of Tensor of shape (B, S, nsample), int64
        The ``nsample`` nearest points within ``radius``, padded with the nearest one
        (which is the only entry when the ball is empty).
    """
    out = []
    for radius, nsample in zip(radii, nsamples, strict=True):
        cols = min(nsample, idx.shape[-1])
        sel = idx[..., :cols]
        first = sel[..., :1]
        sel = torch.where(dist[..., :cols] > radius, first, sel)
        if nsample > cols:
            sel = torch.cat([sel, first.expand(*first.shape[:-1], nsample - cols)], dim=-1)
        out.append(sel.contiguous())
    return out
