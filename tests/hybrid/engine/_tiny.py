"""A tiny model obeying the registry contract, and tiny labelled rooms, for fast tests.

Imported by ``conftest.py`` and by the DDP worker script (which runs outside pytest).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from hybrid.data.cloud import LabeledCloud
from hybrid.models.registry import MODELS, register_model

TINY = "tiny_dual_test"


class TinyDual(nn.Module):
    """Per-point MLP + max pool; seg head sees point and global features (contract of
    ``dual_task_pointnet2``: dict of ``seg_logits``/``scene_logits``/``point_scene_logits``)."""

    def __init__(self, n_classes: int = 15, n_scenes: int = 6, in_channels: int = 6,
                 tasks=("seg", "scene"), point_scene: bool = False, width: int = 16) -> None:
        super().__init__()
        self.config = {"type": TINY, "n_classes": n_classes, "n_scenes": n_scenes,
                       "in_channels": in_channels, "tasks": list(tasks),
                       "point_scene": point_scene, "width": width}
        self.point = nn.Sequential(nn.Conv1d(3 + in_channels, width, 1), nn.BatchNorm1d(width),
                                   nn.ReLU(), nn.Conv1d(width, width, 1), nn.ReLU())
        self.seg_head = nn.Conv1d(2 * width, n_classes, 1)
        self.scene_head = nn.Sequential(nn.Linear(width, width), nn.ReLU(), nn.Dropout(0.3),
                                        nn.Linear(width, n_scenes))
        self.point_scene_head = nn.Conv1d(2 * width, n_scenes, 1) if point_scene else None
        self.set_tasks(seg="seg" in tasks, scene="scene" in tasks)

    def set_tasks(self, seg: bool = True, scene: bool = True) -> None:
        self.tasks = tuple(t for t, on in (("seg", seg), ("scene", scene or not seg)) if on)

    def forward(self, points: torch.Tensor) -> dict:
        f = self.point(points.transpose(1, 2))
        g = f.max(dim=-1).values
        both = torch.cat([f, g[:, :, None].expand_as(f)], dim=1)
        out = {}
        if "seg" in self.tasks:
            out["seg_logits"] = self.seg_head(both).transpose(1, 2)
        if "scene" in self.tasks:
            if self.point_scene_head is not None:
                out["point_scene_logits"] = self.point_scene_head(both).transpose(1, 2)
            else:
                out["scene_logits"] = self.scene_head(g)
        return out


def register() -> bool:
    """Add the tiny model to the registry; True when this call added it."""
    if TINY in MODELS:
        return False
    register_model(TINY)(TinyDual)
    return True


def make_room(seed: int, scene: int, n: int = 300, name: str = "") -> LabeledCloud:
    """A box room: floor (class 2) at z=0, ceiling (1) at z=3, walls (0) elsewhere, a
    'table' (9) blob whose colour depends on the scene, so both tasks are learnable."""
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([0, 0, 0], [4, 3, 3], (n, 3)).astype(np.float32)
    part = rng.integers(0, 4, n)
    xyz[part == 0, 2] = 0.0
    xyz[part == 1, 2] = 3.0
    xyz[part == 2, 0] = 0.0
    labels = np.choose(part, [2, 1, 0, 9])
    rgb = np.choose(part[:, None], [[120, 80, 60], [240, 240, 240], [200, 200, 180],
                                    [40 * scene + 20, 30, 200 - 40 * scene]])
    rgb = np.clip(rgb + rng.integers(-10, 10, (n, 3)), 0, 255).astype(np.uint8)
    return LabeledCloud(xyz=xyz, rgb=rgb, labels=labels, scene=scene,
                        name=name or f"room_{scene}_{seed}")


def make_rooms(per_scene: int, scenes=(0, 3), n: int = 300, seed: int = 0) -> list[LabeledCloud]:
    return [make_room(seed + 100 * s + k, s, n) for s in scenes for k in range(per_scene)]
