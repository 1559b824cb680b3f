"""Validation of a model during training, and the storage strategy that decides from
the validation scores whether an epoch's weights become ``best.pt`` ([Dual-task] §3.2 (4),
Fig. 4)."""

from __future__ import annotations

import math

import torch
from torch.utils.data import DataLoader

from hybrid.engine import distributed as D
from hybrid.engine.evaluate import ConfusionAccumulator
from hybrid.engine.outputs import scene_probabilities


def storage_decision(mious: dict[str, float], best: dict[str, float],
                     strategy: str) -> tuple[bool, dict[str, float]]:
    """Whether to save ``best.pt`` after an epoch, and the updated per-task bests.

    Parameters
    ----------
    mious : dict
        Validation mIoU of each active task this epoch, e.g. ``{"scene": .6, "seg": .7}``.
    best : dict
        Best mIoU of each task so far (0 before the first epoch).
    strategy : {"single_task", "full_task"}
        ``single_task``: save when any task beats its own best; ``full_task``: only when
        every active task does. Either way each best is the running maximum.

    Returns
    -------
    save : bool
    best : dict
        A new dict.

    Examples
    --------
    >>> storage_decision({"scene": 0.5, "seg": 0.4}, {"scene": 0.6, "seg": 0.3}, "single_task")
    (True, {'scene': 0.6, 'seg': 0.4})
    >>> storage_decision({"scene": 0.5, "seg": 0.4}, {"scene": 0.6, "seg": 0.3}, "full_task")
    (False, {'scene': 0.6, 'seg': 0.4})
    """
    improved = [value > best[task] for task, value in mious.items()]
    save = bool(improved) and (any(improved) if strategy == "single_task" else all(improved))
    new = dict(best)
    for task, value in mious.items():
        new[task] = max(best[task], value) if not math.isnan(value) else best[task]
    return save, new


@torch.no_grad()
def validate(model: torch.nn.Module, loader: DataLoader | None, n_classes: int,
             n_scenes: int, ctx: D.DistContext | None = None, *,
             seg_loader: DataLoader | None = None) -> dict:
    """Scores of ``model`` on the samples of ``loader`` (summed over DDP ranks).

    Parameters
    ----------
    loader : DataLoader or None
        Samples scored for both tasks, or only for the scene when ``seg_loader`` is given.
    seg_loader : DataLoader, optional
        Samples scored for segmentation only (two-scale training: columns).

    Returns
    -------
    dict
        ``val_seg_oacc``, ``val_seg_miou`` (over the sampled points) when the model
        outputs ``seg_logits``; ``val_scene_oacc``, ``val_scene_miou`` (over samples)
        when it outputs scene logits (per-point ones averaged over the sample's points).
    """
    ctx = ctx or D.DistContext()
    model.eval()
    acc = ConfusionAccumulator(n_classes, n_scenes)
    for source, seg_on, scene_on in ((loader, seg_loader is None, True),
                                     (seg_loader, True, False)):
        for batch in source or ():
            out = model(batch["points"].to(ctx.device))
            seg_probs = out["seg_logits"].softmax(-1) if seg_on and "seg_logits" in out else None
            scene_probs = scene_probabilities(out) if scene_on else None
            scene = batch["scene"]
            acc.add(seg_true=batch["seg"], seg_probs=seg_probs,
                    scene_true=scene[:, 0] if scene.dim() == 2 else scene,
                    scene_probs=scene_probs)
    acc.reduce(ctx)
    return {f"val_{k}": v for k, v in acc.summary().items()}
