"""Reading a model's output dict: what training, validation and inference share.

Lives below both :mod:`hybrid.infer` and :mod:`hybrid.engine.trainer`, so neither has
to import the other.
"""

from __future__ import annotations

import torch


def scene_probabilities(outputs: dict) -> torch.Tensor | None:
    """Scene probabilities (B, S) from a model's outputs.

    ``softmax(scene_logits)``, or the mean over points of
    ``softmax(point_scene_logits)`` for point-based models (the scene is the argmax of
    the mean per-point probability); None when the scene task is off.
    """
    if "point_scene_logits" in outputs:
        return outputs["point_scene_logits"].softmax(-1).mean(dim=1)
    if "scene_logits" in outputs:
        return outputs["scene_logits"].softmax(-1)
    return None
