"""Checkpoints: everything needed to rebuild a model, use it, and resume its training.

A checkpoint is a dict of tensors and plain containers (str, int, float, bool, None,
lists, dicts) so that it loads with ``torch.load(..., weights_only=True)``, the only way
this module reads one. It holds:

``format``, ``version``
    ``"hybrid-checkpoint"`` and :data:`FORMAT_VERSION`.
``model_state``, ``model_config``
    The weights and the config dict that rebuilds the model
    (:func:`hybrid.models.registry.build_model`).
``taxonomy``, ``input_spec``
    The label space (:meth:`hybrid.data.taxonomy.Taxonomy.to_dict`) and how points
    become inputs (:class:`hybrid.engine.dataset.InputSpec`).
``train_config``, ``epoch``, ``metrics``, ``extra``
    The training config (dict), the number of completed epochs, that epoch's metrics and
    free-form training state (best scores, metric history).
``optimizer_state``, ``scheduler_state``, ``rng_state``
    For exact resumption; ``rng_state`` is a list with one entry per process (torch,
    CUDA, numpy and Python generators).

Loading checks the model config and the taxonomy against what the caller expects and
raises :class:`hybrid.errors.CheckpointError` with the difference; a missing, truncated
or foreign file also raises :class:`~hybrid.errors.CheckpointError`.
"""

from __future__ import annotations

import json
import logging
import os
import random
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hybrid.data.taxonomy import Taxonomy
from hybrid.engine.dataset import InputSpec
from hybrid.errors import CheckpointError, first_line
from hybrid.fileio import atomic_path

logger = logging.getLogger(__name__)

FORMAT = "hybrid-checkpoint"
FORMAT_VERSION = 1
_REQUIRED = ("model_state", "model_config", "taxonomy", "input_spec", "epoch")
#: Model-config keys renamed since checkpoints were first written (old -> new): older
#: files load with the new names.
RENAMED_MODEL_KEYS = {"num_classes": "n_classes", "num_scenes": "n_scenes"}


@dataclass
class Checkpoint:
    """A loaded checkpoint (see the module docstring for the fields)."""

    path: Path
    model_state: dict[str, torch.Tensor]
    model_config: dict
    taxonomy: Taxonomy
    input_spec: InputSpec
    epoch: int
    train_config: dict | None = None
    metrics: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    optimizer_state: dict | None = None
    scheduler_state: dict | None = None
    rng_state: list | None = None


def plain(data: Any) -> Any:
    """``data`` as JSON-like plain containers (tuples become lists, numpy scalars
    Python numbers), the form checkpoints store and compare configs in."""
    return json.loads(json.dumps(data, default=lambda v: v.tolist() if hasattr(v, "tolist")
                                 else str(v)))


def unwrap(model: torch.nn.Module) -> torch.nn.Module:
    """The model inside a ``DistributedDataParallel`` wrapper (or the model itself)."""
    return getattr(model, "module", model)


def save_checkpoint(path: str | os.PathLike, model: torch.nn.Module, *, taxonomy: Taxonomy,
                    input_spec: InputSpec, epoch: int = 0, train_config: dict | None = None,
                    metrics: dict | None = None, extra: dict | None = None,
                    optimizer: torch.optim.Optimizer | None = None,
                    scheduler: Any = None, rng_state: list | None = None) -> Path:
    """Write a checkpoint atomically (temporary file, then rename).

    Parameters
    ----------
    path : path-like
    model : torch.nn.Module
        Must have a ``config`` dict attribute (all registry models do); a DDP wrapper is
        unwrapped.
    taxonomy : Taxonomy
    input_spec : InputSpec
    epoch : int, default=0
        Completed epochs.
    train_config, metrics, extra : dict, optional
        Stored as plain containers.
    optimizer, scheduler : optional
        Their ``state_dict()`` is stored for resuming.
    rng_state : list, optional
        One :func:`rng_state` per process.

    Returns
    -------
    Path
    """
    model = unwrap(model)
    data = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "model_state": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "model_config": plain(model.config),
        "taxonomy": taxonomy.to_dict(),
        "input_spec": input_spec.to_dict(),
        "epoch": int(epoch),
        "train_config": plain(train_config),
        "metrics": plain(metrics or {}),
        "extra": plain(extra or {}),
        "optimizer_state": None if optimizer is None else optimizer.state_dict(),
        "scheduler_state": None if scheduler is None else plain(scheduler.state_dict()),
        "rng_state": rng_state,
    }
    with atomic_path(path) as tmp:
        torch.save(data, tmp)
    logger.debug("saved checkpoint %s (epoch %d)", path, epoch)
    return Path(path)


def load_checkpoint(path: str | os.PathLike, *, map_location: Any = "cpu",
                    model_config: dict | None = None,
                    taxonomy: Taxonomy | None = None) -> Checkpoint:
    """Read a checkpoint with ``torch.load(weights_only=True)`` and check it.

    Parameters
    ----------
    path : path-like
    map_location : default="cpu"
        Passed to :func:`torch.load`.
    model_config : dict, optional
        When given, the stored model config must equal it.
    taxonomy : Taxonomy, optional
        When given, the stored classes and scenes must equal its own.

    Returns
    -------
    Checkpoint

    Raises
    ------
    CheckpointError
        Missing, corrupt or foreign file; mismatched model config or taxonomy.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise CheckpointError(f"checkpoint {path} cannot be read (corrupt, truncated, or not a "
                              "torch checkpoint): torch.save writes a zip archive, and this "
                              "file is not one")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # torch raises many types for damaged or foreign files
        raise CheckpointError(f"checkpoint {path} cannot be read (corrupt, truncated, or not "
                              f"a plain-tensor checkpoint): {_load_error(exc)}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a hybrid checkpoint (no format={FORMAT!r} entry); "
                              "it was not written by hybrid.engine.checkpoint.save_checkpoint")
    if data.get("version", 0) > FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path} has format version {data['version']}, newer "
                              f"than this toolkit's {FORMAT_VERSION}; upgrade hybrid")
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks {', '.join(missing)}; it is incomplete")
    try:
        stored_taxonomy = Taxonomy.from_dict(data["taxonomy"])
        spec = InputSpec.from_dict(data["input_spec"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path} has a malformed taxonomy or input spec: "
                              f"{exc}") from None
    if not isinstance(data["model_config"], dict):
        raise CheckpointError(f"checkpoint {path} has a malformed model config")
    _check_weights(data["model_state"], path)
    data["model_config"] = {RENAMED_MODEL_KEYS.get(k, k): v
                            for k, v in data["model_config"].items()}
    if model_config is not None:
        check_model_config(data["model_config"], model_config, path)
    if taxonomy is not None and not taxonomy.same_labels(stored_taxonomy):
        raise CheckpointError(
            f"checkpoint {path} was trained on classes {list(stored_taxonomy.classes)} and "
            f"scenes {list(stored_taxonomy.scenes)}, but the data uses classes "
            f"{list(taxonomy.classes)} and scenes {list(taxonomy.scenes)}; use data with the "
            "checkpoint's taxonomy or retrain"
        )
    return Checkpoint(
        path=path, model_state=data["model_state"], model_config=data["model_config"],
        taxonomy=stored_taxonomy, input_spec=spec, epoch=int(data["epoch"]),
        train_config=data.get("train_config"), metrics=data.get("metrics") or {},
        extra=data.get("extra") or {}, optimizer_state=data.get("optimizer_state"),
        scheduler_state=data.get("scheduler_state"), rng_state=data.get("rng_state"),
    )


def _check_weights(state: Any, path: Path) -> None:
    # a diverged run or a damaged file: NaN/inf weights would label every point the same
    if not isinstance(state, dict):
        raise CheckpointError(f"checkpoint {path} has a malformed model_state (expected a "
                              f"mapping of parameter names to tensors, got "
                              f"{type(state).__name__})")
    bad = [name for name, value in state.items()
           if isinstance(value, torch.Tensor) and value.is_floating_point()
           and not bool(torch.isfinite(value).all())]
    if bad:
        raise CheckpointError(f"checkpoint {path} holds NaN or infinite weights in {len(bad)} "
                              f"tensor(s), first {bad[0]!r}; the training diverged or the "
                              "file is damaged: use an earlier checkpoint or retrain")


def _state_dict_error(exc: Exception) -> str:
    # load_state_dict's message opens with "Error(s) in loading state_dict for X:" and
    # lists the missing, unexpected and mis-sized weights on the lines below
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    if len(lines) > 1 and lines[0].startswith("Error(s) in loading state_dict"):
        detail = " ".join(lines[1:])
        return detail if len(detail) <= 300 else detail[:297] + "..."
    return lines[0] if lines else type(exc).__name__


def _load_error(exc: Exception) -> str:
    # the reason in torch's error; its weights-only refusal opens with advice to load the
    # file with weights_only=False, which would run whatever code the file holds
    text = str(exc).strip()
    marker = "WeightsUnpickler error:"
    if marker in text:
        reason = text.split(marker, 1)[1].strip().split("\n\n")[0].split(". ")[0].strip()
        return f"torch's weights-only loader refused it ({reason})"
    return first_line(exc)


def check_model_config(stored: dict, expected: dict, path: str | os.PathLike) -> None:
    """Raise :class:`CheckpointError` naming the keys where two model configs differ."""
    stored, expected = plain(stored), plain(expected)
    if stored == expected:
        return
    diffs = [f"{k}: checkpoint {stored.get(k, '<absent>')!r} vs expected "
             f"{expected.get(k, '<absent>')!r}"
             for k in sorted(set(stored) | set(expected)) if stored.get(k) != expected.get(k)]
    raise CheckpointError(f"checkpoint {path} holds a different model ({'; '.join(diffs)}); "
                          "build the model from the checkpoint (load_model) or use a matching "
                          "config")


def load_model(path: str | os.PathLike, *, device: str | torch.device | None = None,
               taxonomy: Taxonomy | None = None) -> torch.nn.Module:
    """Rebuild the model stored in a checkpoint, in eval mode.

    The returned model also carries ``input_spec`` (:class:`InputSpec`) and ``taxonomy``
    attributes, which :func:`hybrid.infer.predict` uses.

    Parameters
    ----------
    path : path-like
    device : str or torch.device, optional
        Default: CPU.
    taxonomy : Taxonomy, optional
        Checked against the checkpoint's (see :func:`load_checkpoint`).

    Raises
    ------
    CheckpointError
        See :func:`load_checkpoint`; also when the weights do not fit the rebuilt model.
    """
    return model_from_checkpoint(load_checkpoint(path, taxonomy=taxonomy), device=device)


def model_from_checkpoint(ckpt: Checkpoint, *,
                          device: str | torch.device | None = None) -> torch.nn.Module:
    """The model of an already loaded :class:`Checkpoint` (see :func:`load_model`)."""
    from hybrid.models.registry import build_model

    try:
        model = build_model(ckpt.model_config)
        model.load_state_dict(ckpt.model_state)
    except (RuntimeError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {ckpt.path}: the weights do not fit model "
                              f"{ckpt.model_config}: {_state_dict_error(exc)}") from None
    model.input_spec = ckpt.input_spec
    model.taxonomy = ckpt.taxonomy
    return model.to(device or "cpu").eval()


def rng_state() -> dict:
    """The state of the torch (CPU and CUDA), numpy and Python global generators, as
    tensors and plain containers."""
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002  (libraries' global)
    version, internal, gauss = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "numpy": {"name": name, "keys": torch.from_numpy(keys.astype(np.int64)), "pos": pos,
                  "has_gauss": has_gauss, "cached_gaussian": cached},
        "python": [version, list(internal), gauss],
    }


def set_rng_state(state: dict) -> None:
    """Restore what :func:`rng_state` returned."""
    torch.set_rng_state(state["torch"])
    if state["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
    n = state["numpy"]
    legacy = (n["name"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
              n["cached_gaussian"])
    np.random.set_state(legacy)  # noqa: NPY002
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
