"""Schedules of a training run: which sample kinds it trains on, the order of their
batches through an epoch, and the learning rate of every optimiser step."""

from __future__ import annotations

import math
from collections.abc import Sequence

from hybrid.engine.config import TrainConfig


def batch_kinds(sampling: str, tasks: Sequence[str]) -> tuple[str, ...]:
    """Which sample kinds a run trains on: ``("room",)`` for whole-room sampling;
    for two-scale sampling ``"column"`` when the model segments and ``"room"`` when it
    recognises scenes.

    >>> batch_kinds("two_scale", ("seg", "scene")), batch_kinds("two_scale", ("seg",))
    (('room', 'column'), ('column',))
    """
    if sampling == "room":
        return ("room",)
    return tuple(k for k, t in (("room", "scene"), ("column", "seg")) if t in tasks)


def interleave(counts: dict[str, int]) -> list[str]:
    """An even interleaving of ``counts[k]`` batches of each kind ``k``: batch ``j`` of
    kind ``k`` sits at ``(j + 0.5) / counts[k]`` of the epoch (ties in ``counts``' order).

    >>> interleave({"room": 2, "column": 4})
    ['column', 'room', 'column', 'column', 'room', 'column']
    """
    slots = [((j + 0.5) / n, i, kind) for i, (kind, n) in enumerate(counts.items())
             for j in range(n)]
    return [kind for _, _, kind in sorted(slots)]


def lr_factor(config: TrainConfig, step: int, steps_per_epoch: int) -> float:
    """The learning rate of optimiser step ``step`` (0-based) as a fraction of
    ``config.lr``: linear warm-up over ``warmup_epochs``, then the ``step`` decay
    (``lr_gamma ** (epoch // lr_step)``, the epoch being ``step // steps_per_epoch``) or
    the cosine from 1 down to ``lr_min / lr`` at the last step.

    >>> from hybrid.engine.config import TrainConfig
    >>> cfg = TrainConfig(epochs=6, lr_step=2, lr_gamma=0.5)
    >>> [lr_factor(cfg, s, 10) for s in (0, 19, 20, 39, 40)]  # epochs 0, 1, 2, 3, 4
    [1.0, 1.0, 0.5, 0.5, 0.25]
    """
    steps_per_epoch = max(int(steps_per_epoch), 1)
    warm = config.warmup_epochs * steps_per_epoch
    if step < warm:
        return (step + 1) / warm
    if config.lr_schedule == "step":
        epoch = step // steps_per_epoch
        return config.lr_gamma ** (epoch // config.lr_step) if config.lr_step else 1.0
    total = config.epochs * steps_per_epoch - 1
    progress = min((step - warm) / max(total - warm, 1.0), 1.0)
    floor = config.lr_min / config.lr
    return floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * progress))
