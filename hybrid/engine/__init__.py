"""Training, checkpoints, distributed data parallelism and evaluation.

=====================  ===================================================================
``config``             :class:`TrainConfig` (paper defaults) and :class:`AugmentConfig`
``dataset``            samples of rooms (:class:`RoomSamples`): whole rooms or columns,
                       augmentation
``features``           :class:`InputSpec`, the room frame, per-point input features
``columns``            whole-room draws, vertical columns, the inference sliding grid
``outputs``            reading model outputs (scene probabilities)
``losses``             ``k1·CE(scene) + k2·CE(seg)`` (:class:`DualTaskLoss`), class weights
``checkpoint``         save/load (``weights_only=True``), :func:`load_model`
``trainer``            :class:`Trainer` / :func:`train`: the epoch loop, resume, metrics
``schedule``           sample kinds, batch order and learning rate of a run
``validation``         validation scores during training, the storage strategies
``distributed``        DDP under ``torchrun`` (gloo on CPU, nccl on CUDA)
``evaluate``           whole-room scores of a model or checkpoint
``precision``          float32 matrix-product precision (bfloat16 GEMMs on AMX CPUs)
=====================  ===================================================================

Inference is :func:`hybrid.infer.predict`. Names are imported lazily, so
``import hybrid.engine`` stays cheap and free of import cycles.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "TrainConfig": "config", "AugmentConfig": "dataset", "InputSpec": "features",
    "RoomSamples": "dataset", "DualTaskLoss": "losses", "dual_task_loss": "losses",
    "class_weights": "losses", "save_checkpoint": "checkpoint",
    "load_checkpoint": "checkpoint", "load_model": "checkpoint", "Trainer": "trainer",
    "train": "trainer", "evaluate_checkpoint": "evaluate", "matmul_precision": "precision",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hybrid.engine' has no attribute {name!r}")
    return getattr(importlib.import_module(f"hybrid.engine.{_EXPORTS[name]}"), name)
