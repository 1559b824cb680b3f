"""PointNet / PointNet++ building blocks on channels-last tensors.

Every point-wise MLP is a stack of ``Linear (no bias) -> BatchNorm -> ReLU`` on the rows
of a ``(..., C)`` tensor (the 1x1 convolutions of the papers, as one GEMM each).
Set abstraction uses three exact rewrites of the public port's computation that cut its
cost on CPU without changing the function computed:

* the first layer of each scale's MLP is applied to the N source points *before*
  grouping (``W [x_j - c; f_j] = (W [x_j; f_j]) - W_xyz c``), so the (B, S, k, 3 + C)
  grouped input is never built;
* the max-pool over a ball comes before the last ReLU (``max`` and ReLU commute), so
  the last layer's activations are pooled before they are kept;
* broadcast-and-concatenate of a per-cloud feature before a Linear is a per-cloud bias
  (``W [f; g] = W_f f + W_g g``), computed once per cloud.

Neighbour search and gathering go through :mod:`hybrid.models.ops` (backend chosen by
device or ``ops.use_backend``). Under the ``cpu`` backend a ball MLP of two or more
layers runs as one fused kernel (:mod:`hybrid.models.ops.grouped_mlp`) that keeps a
fraction of the activations; the ``torch`` and ``dense`` backends (and CUDA) run the
plain modules below, which compute the same function.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from hybrid.models import ops
from hybrid.models.ops.grouped_mlp import fused_grouped_mlp

__all__ = ["ClassifierHead", "FeaturePropagation", "GlobalSetAbstraction", "GroupedMLP",
           "SALevel", "SegmentationDecoder", "SetAbstraction", "SharedMLP", "dropout"]


def dropout(x: torch.Tensor, p: float, training: bool) -> torch.Tensor:
    """Inverted dropout, as ``F.dropout``: zero each entry with probability ``p``, scale
    the rest by ``1 / (1 - p)``.

    The mask is ``torch.rand(...) >= p`` instead of ``bernoulli_``, which on CPU takes
    about 2.5x as long (80 ms for the (8, 4096, 128) features of a training batch).
    """
    if not training or p == 0:
        return x
    if p == 1:
        return torch.zeros_like(x)
    keep = torch.rand(x.shape, dtype=x.dtype, device=x.device) >= p
    return x * keep.to(x.dtype).mul_(1.0 / (1.0 - p))


class SALevel(NamedTuple):
    """Hyper-parameters of one set-abstraction level (``SetAbstraction(*level, in_channels)``)."""

    npoint: int
    radii: tuple[float, ...]
    nsamples: tuple[int, ...]
    mlps: tuple[tuple[int, ...], ...]


class SharedMLP(nn.Module):
    """Point-wise MLP: per layer ``Linear (no bias) -> BatchNorm -> ReLU``.

    Parameters
    ----------
    in_channels : int
        Input width C.
    widths : sequence of int
        Output width of every layer.
    global_channels : int, default=0
        Width G of an optional per-cloud feature concatenated to every row of the input
        (implemented as a per-cloud bias of the first layer).
    last_relu : bool, default=True
        Whether the last layer has its ReLU (PointNet's encoder has none).
    dropout : float, default=0.0
        Dropout after every ReLU but the last layer's.

    Input ``x`` of shape (B, ..., C) -> output (B, ..., widths[-1]); BatchNorm statistics
    run over all rows.
    """

    def __init__(self, in_channels: int, widths: Sequence[int], *, global_channels: int = 0,
                 last_relu: bool = True, dropout: float = 0.0) -> None:
        super().__init__()
        widths = list(widths)
        self.linears = nn.ModuleList(nn.Linear(i, o, bias=False)
                                     for i, o in zip([in_channels, *widths[:-1]], widths, strict=True))
        self.norms = nn.ModuleList(nn.BatchNorm1d(w) for w in widths)
        self.global_linear = (nn.Linear(global_channels, widths[0], bias=False)
                              if global_channels else None)
        self.last_relu = last_relu
        self.dropout = dropout
        self.out_channels = widths[-1]

    def forward(self, x: torch.Tensor, global_feat: torch.Tensor | None = None,
                pool_dim: int | None = None) -> torch.Tensor:
        """``x`` (B, ..., C); ``global_feat`` (B, G), or None for an empty (zero) slot;
        ``pool_dim`` as in :meth:`tail`."""
        h = self.linears[0](x)
        if global_feat is not None and self.global_linear is not None:
            g = self.global_linear(global_feat)
            h = h + g.view(g.shape[0], *([1] * (h.dim() - 2)), g.shape[1])
        return self.tail(h, pool_dim)

    def tail(self, h: torch.Tensor, pool_dim: int | None = None) -> torch.Tensor:
        """Run the MLP from the first layer's pre-normalisation output ``h`` (B, ..., w1).

        With ``pool_dim``, the last layer's normalised output is max-pooled over that
        axis before its ReLU.
        """
        lead = h.shape[:-1]
        rows = h.reshape(-1, h.shape[-1])  # 2-D rows: BatchNorm's fast path, no in-place on views
        last = len(self.norms) - 1
        for i, norm in enumerate(self.norms):
            if i:
                rows = self.linears[i](rows)
            rows = norm(rows)
            if i == last:
                break
            rows = F.relu(rows, inplace=True)
            rows = dropout(rows, self.dropout, self.training)
        out = rows.view(*lead, rows.shape[-1])
        if pool_dim is not None:
            out = out.max(pool_dim).values
        return F.relu(out) if self.last_relu else out


class GroupedMLP(nn.Module):
    """One PointNet over balls: MLP on ``[x_j - c; f_j]`` for every neighbour j, max over j.

    Parameters
    ----------
    in_channels : int
        Feature width C of the source points (0 for xyz only); the MLP sees 3 + C.
    widths : sequence of int
        MLP widths; the output has ``widths[-1]`` channels.
    """

    def __init__(self, in_channels: int, widths: Sequence[int]) -> None:
        super().__init__()
        self.mlp = SharedMLP(3 + in_channels, widths)
        self.out_channels = self.mlp.out_channels

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None,
                centers: torch.Tensor | None = None, idx: torch.Tensor | None = None
                ) -> torch.Tensor:
        """Pool the balls ``idx`` (B, S, k) around ``centers`` (B, S, 3) -> (B, S, width).

        ``xyz`` (B, N, 3), ``feats`` (B, N, C) or None. Without ``idx`` all N points form
        one group with absolute coordinates (the centre is the origin), -> (B, 1, width).
        """
        weight = self.mlp.linears[0].weight
        src = xyz if feats is None else torch.cat([xyz, feats], -1)
        first = F.linear(src, weight)
        if idx is None:
            return self.mlp.tail(first.unsqueeze(1), pool_dim=2)
        centre_term = F.linear(centers, weight[:, :3])
        if (len(self.mlp.norms) > 1 and first.dtype in (torch.float32, torch.float64)
                and ops.get_backend(first) == "cpu"):
            return F.relu(fused_grouped_mlp(first, centre_term, idx, self.mlp.linears[1:],
                                            self.mlp.norms, self.training))
        return self.mlp.tail(ops.group(first, idx) - centre_term.unsqueeze(2), pool_dim=2)


def _sample(xyz: torch.Tensor, npoint: int, training: bool) -> torch.Tensor:
    """FPS centres (B, min(npoint, N), 3): a random start while training, index 0 otherwise."""
    idx = ops.farthest_point_sample(xyz, min(npoint, xyz.shape[1]),
                                    start="random" if training else 0)
    return ops.group(xyz, idx.unsqueeze(-1)).squeeze(2)


class SetAbstraction(nn.Module):
    """PointNet++ set abstraction with multi-scale grouping (one scale = SSG).

    Parameters
    ----------
    npoint : int
        Centres sampled by FPS; ``min(npoint, N)`` for clouds of N points.
    radii : sequence of float
        Ball radius per scale, in input units.
    nsamples : sequence of int
        Neighbours per ball per scale.
    mlps : sequence of sequence of int
        MLP widths per scale.
    in_channels : int
        Feature width C of the input points (0: xyz only).

    ``forward(xyz (B, N, 3), feats (B, N, C) | None)`` -> ``(new_xyz (B, S, 3),
    new_feats (B, S, sum of last widths))``.
    """

    def __init__(self, npoint: int, radii: Sequence[float], nsamples: Sequence[int],
                 mlps: Sequence[Sequence[int]], in_channels: int) -> None:
        super().__init__()
        self.npoint, self.radii, self.nsamples = npoint, tuple(radii), tuple(nsamples)
        self.scales = nn.ModuleList(GroupedMLP(in_channels, widths) for widths in mlps)
        self.out_channels = sum(s.out_channels for s in self.scales)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        centers = _sample(xyz, self.npoint, self.training)
        idxs = ops.ball_query_multiscale(xyz, centers, self.radii, self.nsamples)
        pooled = [scale(xyz, feats, centers, idx) for scale, idx in zip(self.scales, idxs, strict=True)]
        return centers, torch.cat(pooled, -1)


class GlobalSetAbstraction(nn.Module):
    """Group-all set abstraction: one PointNet over every point -> a per-cloud feature.

    ``forward(xyz (B, N, 3), feats (B, N, C) | None)`` -> (B, widths[-1]).
    """

    def __init__(self, in_channels: int, widths: Sequence[int]) -> None:
        super().__init__()
        self.pointnet = GroupedMLP(in_channels, widths)
        self.out_channels = self.pointnet.out_channels

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None) -> torch.Tensor:
        return self.pointnet(xyz, feats).squeeze(1)


class FeaturePropagation(nn.Module):
    """PointNet++ feature propagation: 3-NN interpolation, skip concatenation, MLP.

    Parameters
    ----------
    in_channels : int
        Skip width + interpolated width.
    widths : sequence of int
        MLP widths.
    global_channels : int, default=0
        Width of an optional per-cloud feature concatenated to every point (the dual-task
        model's scene feature).

    ``forward(xyz_dst (B, N, 3), xyz_src (B, S, 3), feats_dst (B, N, C1) | None,
    feats_src (B, S, C2), global_feat (B, G) | None)`` -> (B, N, widths[-1]).
    """

    def __init__(self, in_channels: int, widths: Sequence[int], global_channels: int = 0) -> None:
        super().__init__()
        self.mlp = SharedMLP(in_channels, widths, global_channels=global_channels)
        self.out_channels = self.mlp.out_channels

    def forward(self, xyz_dst: torch.Tensor, xyz_src: torch.Tensor,
                feats_dst: torch.Tensor | None, feats_src: torch.Tensor,
                global_feat: torch.Tensor | None = None) -> torch.Tensor:
        x = ops.three_nn_interpolate(xyz_dst, xyz_src, feats_src)
        if feats_dst is not None:
            x = torch.cat([feats_dst, x], -1)
        return self.mlp(x, global_feat)


class ClassifierHead(nn.Module):
    """``SharedMLP(hidden, dropout) -> Dropout -> Linear(out)`` on (B, ..., C) inputs.

    Parameters
    ----------
    in_channels : int
    hidden : sequence of int
        Hidden widths (e.g. (512, 256) for a cloud classifier, (128,) per point).
    out_channels : int
        Number of logits.
    dropout : float, default=0.5
        Dropout after every hidden layer.
    global_channels : int, default=0
        As in :class:`SharedMLP`.
    """

    def __init__(self, in_channels: int, hidden: Sequence[int], out_channels: int,
                 dropout: float = 0.5, global_channels: int = 0) -> None:
        super().__init__()
        self.mlp = SharedMLP(in_channels, hidden, dropout=dropout, global_channels=global_channels)
        self.dropout = dropout
        self.out = nn.Linear(self.mlp.out_channels, out_channels)

    def hidden(self, x: torch.Tensor, global_feat: torch.Tensor | None = None) -> torch.Tensor:
        """Last hidden features (before the final dropout)."""
        return self.mlp(x, global_feat)

    def classify(self, h: torch.Tensor) -> torch.Tensor:
        """Logits from :meth:`hidden` features."""
        return self.out(dropout(h, self.dropout, self.training))

    def forward(self, x: torch.Tensor, global_feat: torch.Tensor | None = None) -> torch.Tensor:
        return self.classify(self.hidden(x, global_feat))


class SegmentationDecoder(nn.Module):
    """Feature propagation from the deepest set-abstraction level back to the input points.

    Parameters
    ----------
    level_channels : sequence of int
        Feature width of every level, input points first (level 0's features are not a
        skip input, as in the PointNet++ segmentation models).
    widths : sequence of sequence of int
        MLP widths of each FP layer, deepest first (one per level above 0).
    global_channels : int, default=0
        Width of a per-cloud feature given to the last FP layer (see
        :class:`FeaturePropagation`).

    ``forward(levels, global_feat=None)`` takes ``levels`` = [(xyz, feats), ...] as the
    SA levels produced them (level 0 = the input) and returns (B, N, widths[-1][-1]).
    """

    def __init__(self, level_channels: Sequence[int], widths: Sequence[Sequence[int]],
                 global_channels: int = 0) -> None:
        super().__init__()
        if len(widths) != len(level_channels) - 1:
            raise ValueError(f"need one FP layer per level above the input: {len(level_channels)}"
                             f" levels, {len(widths)} FP widths")
        layers, up = [], level_channels[-1]
        for level, w in zip(range(len(widths) - 1, -1, -1), widths, strict=True):
            skip = level_channels[level] if level else 0
            layers.append(FeaturePropagation(skip + up, w, global_channels if not level else 0))
            up = layers[-1].out_channels
        self.layers = nn.ModuleList(layers)
        self.out_channels = up

    def forward(self, levels: Sequence[tuple[torch.Tensor, torch.Tensor | None]],
                global_feat: torch.Tensor | None = None) -> torch.Tensor:
        xyz_up, feats_up = levels[-1]
        for i, fp in enumerate(self.layers):
            xyz, feats = levels[len(levels) - 2 - i]
            last = i == len(self.layers) - 1
            feats_up = fp(xyz, xyz_up, None if last else feats, feats_up,
                          global_feat if last else None)
            xyz_up = xyz
        return feats_up
