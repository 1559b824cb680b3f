"""Pieces shared by the ``cpu`` and ``torch`` backends (inputs already validated)."""

from __future__ import annotations

from collections.abc import Sequence

import torch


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
