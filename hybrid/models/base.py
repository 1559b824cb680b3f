"""What every model of the zoo shares: its config, input checking and task state.

Every model takes ``points`` of shape (B, N, 3 + in_channels) -- xyz first (normalised
by the data pipeline), then ``in_channels`` features -- and returns a dict of named
outputs: ``"seg_logits"`` (B, N, n_classes) and/or ``"scene_logits"`` (B, n_scenes),
plus ``"point_scene_logits"`` (B, N, n_scenes) for the dual-task model's point-based
mode. ``model.config`` is the dict :func:`hybrid.models.build_model` rebuilds it from.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Iterable
from typing import Any

import torch
from torch import nn

from hybrid.errors import InputError
from hybrid.models.registry import MODELS

__all__ = ["TASKS", "PointModel", "TaskStateWarning"]

logger = logging.getLogger(__name__)

#: Task names, in the order ``model.tasks`` lists them.
TASKS: tuple[str, ...] = ("seg", "scene")


class TaskStateWarning(UserWarning):
    """Both tasks were switched off, so the scene task was switched on ([Dual-task] §3.2)."""


def _positive(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{name} must be a positive int, got {value!r}")
    return value


class PointModel(nn.Module):
    """Base of the model zoo: config, ``tasks`` / ``set_tasks`` and input splitting.

    Parameters
    ----------
    config : dict
        Constructor keyword arguments (stored with the registry ``"type"`` added).
    built_tasks : iterable of {"seg", "scene"}
        Branches this model has; all of them start active.
    """

    def __init__(self, config: dict[str, Any], built_tasks: Iterable[str]) -> None:
        super().__init__()
        name = next((k for k, v in MODELS.items() if v is type(self)), type(self).__name__)
        self.config = {"type": name, **config}
        self.n_classes = _positive("n_classes", config["n_classes"])
        self.n_scenes = _positive("n_scenes", config["n_scenes"])
        in_channels = config["in_channels"]
        if isinstance(in_channels, bool) or not isinstance(in_channels, int) or in_channels < 0:
            raise InputError(f"in_channels must be an int >= 0 (features besides xyz), "
                             f"got {in_channels!r}")
        self.in_channels = in_channels
        self.built_tasks = tuple(t for t in TASKS if t in set(built_tasks))
        self._active = self.built_tasks

    @property
    def tasks(self) -> tuple[str, ...]:
        """Active tasks, a sub-tuple of ``("seg", "scene")``."""
        return self._active

    def set_tasks(self, seg: bool | None = None, scene: bool | None = None) -> tuple[str, ...]:
        """Switch tasks on or off (``None`` leaves one as it is); returns the active tasks.

        A disabled branch is not computed and its output key is absent. Switching both
        off switches the scene task on (with a :class:`TaskStateWarning`), as [Dual-task]
        specifies. Only branches the model was built with can be switched on.
        """
        wanted = {"seg": seg, "scene": scene}
        active = [t for t in TASKS if (t in self._active if wanted[t] is None else bool(wanted[t]))]
        missing = [t for t in active if t not in self.built_tasks]
        if missing:
            raise InputError(f"{self.config['type']} was built with tasks {self.built_tasks} "
                             f"and has no {missing[0]!r} branch; switch it off or build the "
                             "model with it")
        if not active:
            if "scene" not in self.built_tasks:
                raise InputError(f"cannot switch every task off: {self.config['type']} has no "
                                 "scene branch to fall back on; keep 'seg' on")
            warnings.warn("both tasks off: switching the scene task on", TaskStateWarning,
                          stacklevel=2)
            active = ["scene"]
        self._active = tuple(active)
        logger.debug("%s tasks: %s", self.config["type"], self._active)
        return self._active

    def split_points(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Check ``points`` (B, N, 3 + in_channels) and split into xyz and features (or None)."""
        width = 3 + self.in_channels
        if not isinstance(points, torch.Tensor):
            raise InputError(f"points must be a torch.Tensor, got {type(points).__name__}")
        if points.dim() != 3 or points.shape[-1] != width or 0 in points.shape:
            raise InputError(f"points must have shape (B, N, {width}) = xyz + {self.in_channels} "
                             f"features (in_channels={self.in_channels}), B, N >= 1; got "
                             f"{tuple(points.shape)}")
        dtype = next(self.parameters()).dtype
        if points.dtype != dtype:
            raise InputError(f"points are {points.dtype} but the model is {dtype}; convert "
                             f"with points.to({dtype})")
        if self.training and points.shape[0] < 2:
            raise InputError("training-mode BatchNorm needs a batch of >= 2 clouds, got 1; "
                             "call model.eval() to predict a single cloud")
        if not torch.isfinite(points).all():
            raise InputError("points contain NaN or inf; drop or fill those values first")
        return points[..., :3].contiguous(), (points[..., 3:].contiguous()
                                              if self.in_channels else None)
