"""PointNet++ baselines of the ablations: scene classification (MSG) and segmentation
(SSG, MSG), with the layer settings of the public PyTorch port's ``pointnet2_cls_msg``,
``pointnet2_sem_seg`` and ``pointnet2_sem_seg_msg`` (docs/architecture.md has the table).

>>> import torch
>>> from hybrid.models import build_model
>>> model = build_model({"type": "pointnet2_seg_ssg", "n_classes": 15}).eval()
>>> model(torch.rand(2, 200, 9))["seg_logits"].shape
torch.Size([2, 200, 15])
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from hybrid.models.base import PointModel
from hybrid.models.pointnet2_layers import (
    ClassifierHead,
    GlobalSetAbstraction,
    SALevel,
    SegmentationDecoder,
    SetAbstraction,
)
from hybrid.models.registry import register_model

__all__ = ["CLS_MSG_LEVELS", "SEG_FP_WIDTHS", "SEG_MSG_LEVELS", "SEG_SSG_LEVELS",
           "PointNet2ClsMSG", "PointNet2Seg", "PointNet2SegMSG", "PointNet2SegSSG"]

#: Classification MSG levels; a group-all SA [256, 512, 1024] and FC 512-256 follow.
CLS_MSG_LEVELS = (
    SALevel(512, (0.1, 0.2, 0.4), (16, 32, 128), ((32, 32, 64), (64, 64, 128), (64, 96, 128))),
    SALevel(128, (0.2, 0.4, 0.8), (32, 64, 128),
            ((64, 64, 128), (128, 128, 256), (128, 128, 256))),
)
#: Segmentation SSG levels.
SEG_SSG_LEVELS = (
    SALevel(1024, (0.1,), (32,), ((32, 32, 64),)),
    SALevel(256, (0.2,), (32,), ((64, 64, 128),)),
    SALevel(64, (0.4,), (32,), ((128, 128, 256),)),
    SALevel(16, (0.8,), (32,), ((256, 256, 512),)),
)
#: Segmentation MSG levels.
SEG_MSG_LEVELS = (
    SALevel(1024, (0.05, 0.1), (16, 32), ((16, 16, 32), (32, 32, 64))),
    SALevel(256, (0.1, 0.2), (16, 32), ((64, 64, 128), (64, 96, 128))),
    SALevel(64, (0.2, 0.4), (16, 32), ((128, 196, 256), (128, 196, 256))),
    SALevel(16, (0.4, 0.8), (16, 32), ((256, 256, 512), (256, 384, 512))),
)
#: FP widths of both segmentation models, deepest first; a 128 -> 128 -> C head follows.
SEG_FP_WIDTHS = ((256, 256), (256, 256), (256, 128), (128, 128, 128))


def build_levels(levels: Sequence[SALevel], in_channels: int) -> torch.nn.ModuleList:
    """Chain of :class:`SetAbstraction` layers, each fed by the previous one's output."""
    layers = []
    for level in levels:
        layers.append(SetAbstraction(*level, in_channels=in_channels))
        in_channels = layers[-1].out_channels
    return torch.nn.ModuleList(layers)


@register_model("pointnet2_cls_msg")
class PointNet2ClsMSG(PointModel):
    """PointNet++ scene classifier, multi-scale grouping.

    Parameters
    ----------
    n_classes : int, default=15
        Accepted for a uniform config; unused (no segmentation output).
    n_scenes : int, default=6
        Scene logits.
    in_channels : int, default=6
        Feature channels besides xyz.
    dropout : float, default=0.5
        After each FC layer (the public port uses 0.4 then 0.5).

    ``forward(points (B, N, 3 + in_channels))`` -> ``{"scene_logits": (B, n_scenes)}``.
    """

    def __init__(self, *, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 dropout: float = 0.5) -> None:
        super().__init__(dict(n_classes=n_classes, n_scenes=n_scenes,
                              in_channels=in_channels, dropout=dropout), ("scene",))
        self.levels = build_levels(CLS_MSG_LEVELS, in_channels)
        self.group_all = GlobalSetAbstraction(self.levels[-1].out_channels, (256, 512, 1024))
        self.head = ClassifierHead(self.group_all.out_channels, (512, 256), n_scenes, dropout)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        level = self.split_points(points)
        for sa in self.levels:
            level = sa(*level)
        return {"scene_logits": self.head(self.group_all(*level))}


class PointNet2Seg(PointModel):
    """PointNet++ segmentation: SA levels, FP back to every point, per-point head.

    Subclasses fix ``LEVELS``; ``forward(points (B, N, 3 + in_channels))`` ->
    ``{"seg_logits": (B, N, n_classes)}``.
    """

    LEVELS: tuple[SALevel, ...] = ()

    def __init__(self, *, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 dropout: float = 0.5) -> None:
        super().__init__(dict(n_classes=n_classes, n_scenes=n_scenes,
                              in_channels=in_channels, dropout=dropout), ("seg",))
        self.levels = build_levels(self.LEVELS, in_channels)
        self.decoder = SegmentationDecoder(
            [in_channels] + [sa.out_channels for sa in self.levels], SEG_FP_WIDTHS)
        self.head = ClassifierHead(self.decoder.out_channels, (128,), n_classes, dropout)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        levels = [self.split_points(points)]
        for sa in self.levels:
            levels.append(sa(*levels[-1]))
        return {"seg_logits": self.head(self.decoder(levels))}


_SEG_DOC = """PointNet++ segmentation baseline, {kind} (``pointnet2_sem_seg{suffix}`` of the public port).

    Parameters
    ----------
    n_classes : int, default=15
        Per-point class logits.
    n_scenes : int, default=6
        Accepted for a uniform config; unused (no scene output).
    in_channels : int, default=6
        Feature channels besides xyz.
    dropout : float, default=0.5
        Before the last layer of the head.
    """


@register_model("pointnet2_seg_ssg")
class PointNet2SegSSG(PointNet2Seg):
    __doc__ = _SEG_DOC.format(kind="single-scale grouping", suffix="")
    LEVELS = SEG_SSG_LEVELS


@register_model("pointnet2_seg_msg")
class PointNet2SegMSG(PointNet2Seg):
    __doc__ = _SEG_DOC.format(kind="multi-scale grouping", suffix="_msg")
    LEVELS = SEG_MSG_LEVELS
