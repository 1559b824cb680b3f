"""PointNet baselines of the ablations: scene classification and segmentation.

As the public PyTorch port's ``pointnet_cls`` / ``pointnet_sem_seg``, with the input
transform (T-Net on xyz) and without the 64 x 64 feature transform, whose orthogonality
regulariser would need an output besides the task's logits.

>>> import torch
>>> from hybrid.models import build_model
>>> model = build_model({"type": "pointnet_cls", "n_scenes": 6}).eval()
>>> model(torch.rand(2, 100, 9))["scene_logits"].shape
torch.Size([2, 6])
"""

from __future__ import annotations

import torch
from torch import nn

from hybrid.models.base import PointModel
from hybrid.models.pointnet2_layers import ClassifierHead, SharedMLP
from hybrid.models.registry import register_model

__all__ = ["PointNetCls", "PointNetEncoder", "PointNetSeg", "TNet"]


class TNet(nn.Module):
    """Input transform: a PointNet [64, 128, 1024] -> max -> FC 512-256 -> 3 x 3 matrix,
    initialised to the identity.

    ``forward(points (B, N, 3 + C))`` -> (B, 3, 3).
    """

    def __init__(self, in_channels: int) -> None:
        super().__init__()
        self.pointnet = SharedMLP(in_channels, (64, 128, 1024))
        self.fc = SharedMLP(1024, (512, 256))
        self.out = nn.Linear(256, 9)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        delta = self.out(self.fc(self.pointnet(points, pool_dim=1)))
        return delta.view(-1, 3, 3) + torch.eye(3, dtype=delta.dtype, device=delta.device)


class PointNetEncoder(nn.Module):
    """PointNet trunk: T-Net on xyz, per-point MLP 64, then 128 -> 1024 and a max-pool.

    ``forward(xyz (B, N, 3), feats (B, N, C) | None)`` -> (point features (B, N, 64),
    global feature (B, 1024)).
    """

    def __init__(self, in_channels: int) -> None:
        super().__init__()
        self.tnet = TNet(3 + in_channels)
        self.point_mlp = SharedMLP(3 + in_channels, (64,))
        self.global_mlp = SharedMLP(64, (128, 1024), last_relu=False)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        points = xyz if feats is None else torch.cat([xyz, feats], -1)
        xyz = torch.bmm(xyz, self.tnet(points))
        points = xyz if feats is None else torch.cat([xyz, feats], -1)
        point_feats = self.point_mlp(points)
        return point_feats, self.global_mlp(point_feats, pool_dim=1)


_ARGS_DOC = """
    Parameters
    ----------
    n_classes : int, default=15
        Per-point class logits{cls_note}.
    n_scenes : int, default=6
        Scene logits{seg_note}.
    in_channels : int, default=6
        Feature channels besides xyz.
    dropout : float, default={dropout}
        {dropout_note}
    """


@register_model("pointnet_cls")
class PointNetCls(PointModel):
    __doc__ = ("PointNet scene classifier: encoder -> FC 512-256 -> scene logits.\n"
               + _ARGS_DOC.format(cls_note=" (unused: accepted for a uniform config)",
                                  seg_note="", dropout=0.5,
                                  dropout_note="After each FC layer (the public port: 0.4 after the "
                                               "second only).")
               + "\n    ``forward(points)`` -> ``{\"scene_logits\": (B, n_scenes)}``.\n")

    def __init__(self, *, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 dropout: float = 0.5) -> None:
        super().__init__(dict(n_classes=n_classes, n_scenes=n_scenes,
                              in_channels=in_channels, dropout=dropout), ("scene",))
        self.encoder = PointNetEncoder(in_channels)
        self.head = ClassifierHead(1024, (512, 256), n_scenes, dropout)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"scene_logits": self.head(self.encoder(*self.split_points(points))[1])}


@register_model("pointnet_seg")
class PointNetSeg(PointModel):
    __doc__ = ("PointNet segmentation: per-point [64-d feature; global 1024] -> 512, 256, "
               "128 -> class logits.\n"
               + _ARGS_DOC.format(cls_note="", seg_note=" (unused: accepted for a uniform "
                                  "config)", dropout=0.0,
                                  dropout_note="After each hidden layer (the public port has none).")
               + "\n    ``forward(points)`` -> ``{\"seg_logits\": (B, N, n_classes)}``.\n")

    def __init__(self, *, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 dropout: float = 0.0) -> None:
        super().__init__(dict(n_classes=n_classes, n_scenes=n_scenes,
                              in_channels=in_channels, dropout=dropout), ("seg",))
        self.encoder = PointNetEncoder(in_channels)
        self.head = ClassifierHead(64, (512, 256, 128), n_classes, dropout,
                                   global_channels=1024)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        point_feats, global_feat = self.encoder(*self.split_points(points))
        return {"seg_logits": self.head(point_feats, global_feat)}
