"""The dual-task PointNet++ of [Dual-task] (§3.2, Fig. 2): scene type + per-point classes.

Our reading of Figure 2 (recorded in docs/architecture.md):

* **Shared trunk**: SA1 (MSG, 1024 centres, radii 0.05/0.1, nsample 16/32, MLPs
  [16,16,32], [32,32,64]) and the paper's common layer **SA2_1** (256 centres, radii
  0.2/0.4/0.8, nsample 32/64/128, MLPs [64,64,128], [128,128,256], [128,128,256]).
* **Scene branch**: a group-all SA [256, 512, 1024] on SA2_1's output gives the global
  scene feature g (1024); an FC head 512-256 (BatchNorm, ReLU, dropout) gives the scene
  logits.
* **Segmentation branch**: SA3 (64 centres) and SA4 (16 centres) as PointNet++'s MSG
  segmentation model, then FP4..FP1 back to every input point and a per-point head
  128 -> classes.
* **Feature exchange**: g is broadcast to every point and concatenated to the input of
  FP1 (the last FP); the scene head's input is [g; max and mean over the points of the
  segmentation head's 128-d hidden features]. The segmentation branch therefore runs
  before the scene head when both are active.
* **Task state**: ``tasks`` at construction builds the branches; ``set_tasks`` switches
  them at inference. A switched-off branch is not computed and its exchange slot is
  zero (so a dual-trained model run with one task differs from its dual-task output).
  Both off means scene on.
* **Point-based loading** (``point_scene=True``): the scene FC 512-256 output e is
  concatenated to every point's segmentation hidden features; a per-point head
  128 -> scenes gives ``point_scene_logits`` and ``scene_logits = log mean_n
  softmax(point_scene_logits)`` (so its argmax is the argmax of the mean probability).

Centre counts are ``min(npoint, points at that level)``, so any N >= 1 works.

>>> import torch
>>> from hybrid.models import build_model
>>> model = build_model({"type": "dual_task_pointnet2"}).eval()
>>> out = model(torch.rand(2, 300, 9))
>>> out["seg_logits"].shape, out["scene_logits"].shape
(torch.Size([2, 300, 15]), torch.Size([2, 6]))
>>> model.set_tasks(seg=False)
('scene',)
>>> sorted(model(torch.rand(2, 300, 9)))
['scene_logits']
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable

import torch
import torch.nn.functional as F

from hybrid.errors import InputError
from hybrid.models.base import TASKS, PointModel, TaskStateWarning
from hybrid.models.pointnet2 import SEG_FP_WIDTHS, SEG_MSG_LEVELS, build_levels
from hybrid.models.pointnet2_layers import (
    ClassifierHead,
    GlobalSetAbstraction,
    SALevel,
    SegmentationDecoder,
    SharedMLP,
)
from hybrid.models.registry import register_model

__all__ = ["SCENE_FC", "SCENE_SA", "SEG_LEVELS", "SHARED_LEVELS", "DualTaskPointNet2"]

#: Shared trunk: SA1 and the common layer SA2_1.
SHARED_LEVELS = (
    SALevel(1024, (0.05, 0.1), (16, 32), ((16, 16, 32), (32, 32, 64))),
    SALevel(256, (0.2, 0.4, 0.8), (32, 64, 128),
            ((64, 64, 128), (128, 128, 256), (128, 128, 256))),
)
#: Segmentation-only levels after SA2_1 (SA3, SA4 of the MSG segmentation model).
SEG_LEVELS = SEG_MSG_LEVELS[2:]
#: Group-all SA widths of the scene branch (the global scene feature has the last width).
SCENE_SA = (256, 512, 1024)
#: Scene FC widths.
SCENE_FC = (512, 256)
#: Hidden width of the per-point heads (segmentation and point-scene).
HEAD_WIDTH = 128


def _check_tasks(tasks: Iterable[str]) -> tuple[str, ...]:
    if isinstance(tasks, str):
        tasks = (tasks,)
    tasks = tuple(tasks)
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise InputError(f"unknown task(s) {unknown}; tasks are a subset of {TASKS}")
    if not tasks:
        warnings.warn("no task requested: building the scene task", TaskStateWarning,
                      stacklevel=3)
        tasks = ("scene",)
    return tuple(t for t in TASKS if t in tasks)


@register_model("dual_task_pointnet2")
class DualTaskPointNet2(PointModel):
    """Dual-task PointNet++: semantic segmentation and scene recognition ([Dual-task]).

    Parameters
    ----------
    n_classes : int, default=15
        Element classes C (per-point logits).
    n_scenes : int, default=6
        Scene types S.
    in_channels : int, default=6
        Feature channels besides xyz: ``InputSpec.n_channels`` of the training inputs
        (:mod:`hybrid.engine.features`; the default is rgb + room-normalised xyz; with
        normals and height 10). Stored in the model config, so checkpoints rebuild it.
    tasks : iterable of {"seg", "scene"}, default=("seg", "scene")
        Branches to build (all start active); empty builds the scene task (with a
        :class:`~hybrid.models.base.TaskStateWarning`).
    point_scene : bool, default=False
        Per-point scene logits for point-based loading (needs both branches).
    dropout : float, default=0.5
        Dropout of the FC and per-point heads.

    ``forward(points (B, N, 3 + in_channels))`` returns a dict with ``"seg_logits"``
    (B, N, C) when seg is active, ``"scene_logits"`` (B, S) when scene is active, and
    ``"point_scene_logits"`` (B, N, S) when ``point_scene`` and scene is active.
    """

    def __init__(self, *, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 tasks: Iterable[str] = TASKS, point_scene: bool = False,
                 dropout: float = 0.5) -> None:
        tasks = _check_tasks(tasks)
        if point_scene and tasks != TASKS:
            raise InputError(f"point_scene=True needs both branches (per-point features from "
                             f"'seg', the scene head from 'scene'); got tasks={tasks}")
        super().__init__(dict(n_classes=n_classes, n_scenes=n_scenes,
                              in_channels=in_channels, tasks=list(tasks),
                              point_scene=bool(point_scene), dropout=dropout), tasks)
        self.point_scene = bool(point_scene)
        self.trunk = build_levels(SHARED_LEVELS, in_channels)
        trunk_out = self.trunk[-1].out_channels
        has_seg, has_scene = "seg" in tasks, "scene" in tasks
        scene_width = SCENE_SA[-1] if has_scene else 0
        if has_seg:
            self.seg_levels = build_levels(SEG_LEVELS, trunk_out)
            channels = [in_channels] + [sa.out_channels for sa in (*self.trunk, *self.seg_levels)]
            self.seg_decoder = SegmentationDecoder(channels, SEG_FP_WIDTHS,
                                                   global_channels=scene_width)
            self.seg_head = ClassifierHead(self.seg_decoder.out_channels, (HEAD_WIDTH,),
                                           n_classes, dropout)
        if has_scene:
            self.scene_sa = GlobalSetAbstraction(trunk_out, SCENE_SA)
            fc_in = scene_width + (2 * HEAD_WIDTH if has_seg else 0)
            if self.point_scene:
                self.scene_fc = SharedMLP(fc_in, SCENE_FC, dropout=dropout)
                self.point_scene_head = ClassifierHead(HEAD_WIDTH, (HEAD_WIDTH,), n_scenes,
                                                       dropout, global_channels=SCENE_FC[-1])
            else:
                self.scene_head = ClassifierHead(fc_in, SCENE_FC, n_scenes, dropout)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        xyz, feats = self.split_points(points)
        levels = [(xyz, feats)]
        for sa in self.trunk:
            levels.append(sa(*levels[-1]))
        seg_on, scene_on = "seg" in self.tasks, "scene" in self.tasks
        scene_feat = self.scene_sa(*levels[-1]) if scene_on else None
        out: dict[str, torch.Tensor] = {}
        hidden = None
        if seg_on:
            for sa in self.seg_levels:
                levels.append(sa(*levels[-1]))
            hidden = self.seg_head.hidden(self.seg_decoder(levels, scene_feat))
            out["seg_logits"] = self.seg_head.classify(hidden)
        if scene_on:
            out.update(self._scene(scene_feat, hidden, points.shape[1]))
        return out

    def _scene(self, scene_feat: torch.Tensor, hidden: torch.Tensor | None,
               n_points: int) -> dict[str, torch.Tensor]:
        """Scene outputs from g (B, 1024) and the seg hidden features (B, N, 128) or None."""
        parts = [scene_feat]
        if "seg" in self.built_tasks:
            parts.append(torch.cat([hidden.amax(1), hidden.mean(1)], -1) if hidden is not None
                         else scene_feat.new_zeros(len(scene_feat), 2 * HEAD_WIDTH))
        x = torch.cat(parts, -1)
        if not self.point_scene:
            return {"scene_logits": self.scene_head(x)}
        if hidden is None:
            hidden = scene_feat.new_zeros(len(scene_feat), 1, HEAD_WIDTH).expand(-1, n_points, -1)
        point_logits = self.point_scene_head(hidden, self.scene_fc(x))
        scene_logits = torch.logsumexp(F.log_softmax(point_logits, -1), 1) - math.log(n_points)
        return {"point_scene_logits": point_logits, "scene_logits": scene_logits}
