"""Training loop of the dual-task model (and of the single-task baselines).

One epoch: every training sample once (shuffled by ``(seed, epoch)``, split over DDP
ranks), one Adam step per batch with the learning rate of the schedule (warm-up, then
step decay or cosine, set every step), then validation on fixed samples of the
validation rooms (identical every epoch; point-level scores on the sampled points, scene
scores per sample). With ``sampling="room"`` a sample is ``n_points`` of a whole room;
with ``sampling="two_scale"`` column batches (segmentation) and whole-room batches
(scene) alternate evenly through the epoch, and validation scores segmentation on one
fixed column per room and the scene on one fixed whole-room sample per room. For
scores on every point of whole rooms use :func:`hybrid.engine.evaluate.evaluate`.

Files in the run folder (written by rank 0, each atomically):

``config.yaml``
    The :class:`~hybrid.engine.config.TrainConfig` used.
``metrics.csv``, ``metrics.json``
    One row per epoch: learning rate, training losses (total and per task), validation
    scene oAcc/mIoU and segmentation oAcc/mIoU, whether ``best.pt`` was saved, seconds.
``best.pt``
    Saved by the storage strategy ([Dual-task] §3.2 (4), Fig. 4). Both tasks' best
    validation mIoU start at 0 and are running maxima over the epochs. ``single_task``
    (single-task optimum) saves when *any* active task's mIoU beats its own best;
    ``full_task`` (full-task optimum) only when *every* active task's does.
``epoch_XXXX.pt``
    Every ``save_every`` epochs.
``last.pt``
    After every epoch, with optimizer, scheduler and per-rank RNG states: ``resume``
    continues exactly where it stopped (2 epochs + resume to 3 gives the same weights as
    3 epochs in one go).
"""

from __future__ import annotations

import csv
import inspect
import io
import logging
import math
import os
import random
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, DistributedSampler, Subset
from tqdm.auto import tqdm

from hybrid.config import config_to_dict, save_config
from hybrid.data.cloud import LabeledCloud
from hybrid.engine import distributed as D
from hybrid.engine.checkpoint import (
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from hybrid.engine.config import TrainConfig
from hybrid.engine.dataset import RoomSamples, load_split
from hybrid.engine.features import FINE_TUNE_FIELDS, check_input_spec, room_features
from hybrid.engine.losses import DualTaskLoss, class_weights
from hybrid.engine.precision import matmul_precision
from hybrid.engine.schedule import batch_kinds, interleave, lr_factor
from hybrid.engine.validation import storage_decision, validate
from hybrid.errors import InputError
from hybrid.fileio import write_atomic, write_json

logger = logging.getLogger(__name__)

# the schedules and the validation live in their own modules; their names stay
# importable from here, where a run is assembled
__all__ = ["METRIC_COLUMNS", "TASKS", "Trainer", "batch_kinds", "interleave", "lr_factor",
           "model_config_for", "storage_decision", "train", "validate"]

TASKS: tuple[str, ...] = ("scene", "seg")
#: Columns of metrics.csv, in order.
METRIC_COLUMNS: tuple[str, ...] = (
    "epoch", "lr", "train_loss", "train_loss_scene", "train_loss_seg",
    "val_scene_oacc", "val_scene_miou", "val_seg_oacc", "val_seg_miou", "saved_best", "time_s",
)


def model_config_for(config: TrainConfig, n_classes: int, n_scenes: int) -> dict:
    """The full model config of a run: ``config.model`` plus the sizes it implies.

    ``n_classes``, ``n_scenes`` and ``in_channels`` (and ``point_scene=True`` for
    point-based loading) are added to ``config.model_spec()`` where the model's
    constructor takes them.

    Raises
    ------
    InputError
        Unknown model type, a given size that contradicts the data, or point-based
        loading with a model that has no per-point scene output.
    """
    import hybrid.models  # noqa: F401  (registers the model zoo)
    from hybrid.models.registry import MODELS

    out = config.model_spec()
    name = out["type"]
    if name not in MODELS:
        raise InputError(f"unknown model type {name!r}; known types: {', '.join(sorted(MODELS))}")
    params = inspect.signature(MODELS[name]).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    derived = {"n_classes": n_classes, "n_scenes": n_scenes,
               "in_channels": config.input_spec().n_channels}
    if config.loading == "point":
        if "point_scene" not in params and not takes_any:
            raise InputError(f"point-based loading needs per-point scene logits, which model "
                             f"{name!r} does not have; use loading=scene or a dual-task model")
        derived["point_scene"] = True
    for key, value in derived.items():
        if key not in params and not takes_any:
            continue
        if key in out and out[key] != value:
            raise InputError(f"model.{key}={out[key]!r} contradicts the data and features, "
                             f"which give {value!r}; remove it from the model config")
        out[key] = value
    return out


class Trainer:
    """Train a model from a :class:`TrainConfig`; see the module docstring.

    Parameters
    ----------
    config : TrainConfig
    out_dir : path-like
        The run folder.
    train_rooms, val_rooms : sequence of LabeledCloud, optional
        Default: the ``train_split`` / ``val_split`` of ``config.data_root``.

    Attributes
    ----------
    model_ : torch.nn.Module
        The trained model (last epoch, unwrapped from DDP), with ``input_spec`` and
        ``taxonomy`` attributes as :func:`hybrid.engine.checkpoint.load_model` sets them.
    history_ : list of dict
        One row of metrics per epoch (columns :data:`METRIC_COLUMNS`).
    best_ : dict
        Best validation mIoU per active task.
    best_path_ : Path or None
        ``best.pt`` when one was saved.

    Examples
    --------
    One epoch of the small PointNet baseline on two synthetic rooms:

    >>> import tempfile
    >>> from hybrid.data.synthetic import generate_room
    >>> rooms = [generate_room(scene, 0, points=2000) for scene in ("office", "bedroom")]
    >>> config = TrainConfig(model="pointnet_seg", epochs=1, n_points=64, batch_size=2,
    ...                      save_every=0)
    >>> trainer = Trainer(config, tempfile.mkdtemp(), train_rooms=rooms, val_rooms=rooms).fit()
    >>> len(trainer.history_), trainer.best_path_.name
    (1, 'best.pt')
    """

    def __init__(self, config: TrainConfig, out_dir: str | os.PathLike, *,
                 train_rooms: Sequence[LabeledCloud] | None = None,
                 val_rooms: Sequence[LabeledCloud] | None = None) -> None:
        self.config = config
        self.out_dir = Path(out_dir)
        self.train_rooms = train_rooms
        self.val_rooms = val_rooms

    def fit(self, *, resume: bool = False, overwrite: bool = False) -> Trainer:
        """Run the remaining epochs.

        Parameters
        ----------
        resume : bool, default=False
            Continue from ``out_dir/last.pt``.
        overwrite : bool, default=False
            Start afresh even if ``out_dir`` already holds a run.

        Returns
        -------
        self

        Raises
        ------
        InputError
            A run already exists and neither ``resume`` nor ``overwrite`` is given, or
            ``resume`` without ``last.pt``.
        CheckpointError
            ``last.pt`` holds another model or taxonomy.
        """
        cfg = self.config
        last = self.out_dir / "last.pt"
        if resume and not last.is_file():
            raise InputError(f"cannot resume: {last} does not exist; train without --resume")
        if not resume and not overwrite and last.is_file():
            raise InputError(f"{self.out_dir} already holds a run (last.pt); pass --resume to "
                             "continue it, --overwrite to start again, or choose another --out")
        ctx = D.init_distributed(cfg.device)
        try:
            with matmul_precision(cfg.matmul_precision):
                self._fit(ctx, resume)
        finally:
            D.cleanup(ctx)
        return self

    # -- the steps of fit ------------------------------------------------------------------

    def _fit(self, ctx: D.DistContext, resume: bool) -> None:
        cfg = self.config
        last = self.out_dir / "last.pt"
        if cfg.deterministic:
            if ctx.device.type == "cuda":  # cuBLAS needs it for reproducible matmuls
                os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
            torch.use_deterministic_algorithms(True, warn_only=True)
            torch.backends.cudnn.benchmark = False
        data = self._datasets()
        taxonomy, spec = data["train_room"].taxonomy, data["train_room"].spec
        model_config = model_config_for(cfg, taxonomy.n_classes, taxonomy.n_scenes)

        from hybrid.models.registry import build_model

        torch.manual_seed(cfg.seed)  # identical initial weights on every rank
        model = build_model(model_config).to(ctx.device)
        kinds = batch_kinds(cfg.sampling, getattr(model, "tasks", TASKS))
        optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        loss_fn = DualTaskLoss(
            k1=cfg.k1, k2=cfg.k2, variant=cfg.loss,
            seg_weight=class_weights(data["train_room"].class_counts(), cfg.seg_weights),
            scene_weight=class_weights(data["train_room"].scene_counts(), cfg.scene_weights),
        ).to(ctx.device)
        seed_state = np.random.SeedSequence([cfg.seed, ctx.rank]).generate_state(2)
        torch.manual_seed(int(seed_state[0]))  # dropout etc., distinct per rank
        np.random.seed(int(seed_state[1]))  # noqa: NPY002  (for libraries using the global)
        random.seed(int(seed_state[1]))

        samplers, loaders = {}, {}
        for kind in kinds:
            ds = data[f"train_{kind}"]
            samplers[kind] = DistributedSampler(ds, num_replicas=ctx.world_size, rank=ctx.rank,
                                                shuffle=True, seed=cfg.seed)
            # a batch of one sample breaks BatchNorm in training mode: drop it when it occurs
            n = len(samplers[kind])
            loaders[kind] = DataLoader(ds, batch_size=cfg.batch_size, sampler=samplers[kind],
                                       num_workers=cfg.num_workers,
                                       drop_last=n > cfg.batch_size and n % cfg.batch_size == 1,
                                       pin_memory=ctx.device.type == "cuda")
        val_loaders = {kind: DataLoader(Subset(data[f"val_{kind}"], range(
            ctx.rank, len(data[f"val_{kind}"]), ctx.world_size)), batch_size=cfg.batch_size,
            num_workers=cfg.num_workers) for kind in kinds}
        steps_per_epoch = sum(len(loader) for loader in loaders.values())
        scheduler = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda step: lr_factor(cfg, step, steps_per_epoch))

        start, history, best = 0, [], {t: 0.0 for t in TASKS}
        if cfg.init_weights and not resume:  # on resume, last.pt already holds them
            ckpt = load_checkpoint(cfg.init_weights, map_location=ctx.device,
                                   model_config=model.config, taxonomy=taxonomy)
            check_input_spec(ckpt.input_spec, spec, cfg.init_weights, ignore=FINE_TUNE_FIELDS)
            model.load_state_dict(ckpt.model_state)
            logger.info("initialised from %s", cfg.init_weights)
        if resume:
            start, history, best = self._restore(model, optimizer, scheduler, taxonomy, spec,
                                                 steps_per_epoch, ctx)
        if ctx.is_main:
            if not resume:  # --overwrite: no stale checkpoints or metrics of the old run
                for old in [*self.out_dir.glob("epoch_*.pt"), *(
                        self.out_dir / n for n in ("best.pt", "metrics.csv", "metrics.json"))]:
                    old.unlink(missing_ok=True)
            save_config(cfg, self.out_dir / "config.yaml")

        ddp_model = D.wrap_model(model, ctx, find_unused_parameters=len(kinds) > 1)

        ckpt_kw = {"taxonomy": taxonomy, "input_spec": spec, "train_config": config_to_dict(cfg)}
        best_path = self.out_dir / "best.pt"
        self.best_path_ = best_path if resume and best_path.is_file() else None
        started = time.perf_counter()
        for epoch in range(start, cfg.epochs):
            tic = time.perf_counter()
            for kind in kinds:
                samplers[kind].set_epoch(epoch)
                data[f"train_{kind}"].set_epoch(epoch)
            lr = optimizer.param_groups[0]["lr"]
            losses = self._train_epoch(ddp_model, loaders, optimizer, scheduler, loss_fn, ctx,
                                       epoch)
            D.sync_buffers(model, ctx)
            scores = validate(model, val_loaders.get("room"), taxonomy.n_classes,
                              taxonomy.n_scenes, ctx, seg_loader=val_loaders.get("column"))
            mious = {t: scores[f"val_{t}_miou"] for t in TASKS if f"val_{t}_miou" in scores}
            save_best, best = storage_decision(mious, best, cfg.storage)
            row = {"epoch": epoch + 1, "lr": lr, **losses, **scores, "saved_best": save_best,
                   "time_s": time.perf_counter() - tic}
            history.append(row)
            rngs = D.all_gather_object(rng_state(), ctx)
            if ctx.is_main:
                extra = {"history": history, "best": best}
                save_checkpoint(last, model, epoch=epoch + 1, metrics=row, extra=extra,
                                optimizer=optimizer, scheduler=scheduler, rng_state=rngs,
                                **ckpt_kw)
                if save_best:
                    self.best_path_ = save_checkpoint(best_path, model, epoch=epoch + 1,
                                                      metrics=row, extra=extra, **ckpt_kw)
                if cfg.save_every and (epoch + 1) % cfg.save_every == 0:
                    save_checkpoint(self.out_dir / f"epoch_{epoch + 1:04d}.pt", model,
                                    epoch=epoch + 1, metrics=row, extra=extra, **ckpt_kw)
                write_json(self.out_dir / "metrics.json", extra)
                write_atomic(self.out_dir / "metrics.csv",
                             lambda p: p.write_text(_csv(history)))
                logger.info("epoch %d/%d: %s", epoch + 1, cfg.epochs, _summary(row))
            D.barrier(ctx)
            if cfg.time_limit_s and _elapsed_on_all(started, ctx) >= cfg.time_limit_s:
                logger.info("time limit of %.0f s reached after epoch %d", cfg.time_limit_s,
                            epoch + 1)
                break
        # what load_model gives a checkpoint's model, so predict(trainer.model_, ...) cuts
        # the samples and builds the features as in training
        model.input_spec, model.taxonomy = spec, taxonomy
        self.model_, self.history_, self.best_ = model, history, best

    def _datasets(self) -> dict[str, RoomSamples]:
        # "train_room", "val_room" and, for two-scale sampling, "train_column",
        # "val_column": training samples (augmented, new every epoch) and fixed
        # validation samples; room and column samples of a room share its features
        cfg = self.config
        if (self.train_rooms is None or self.val_rooms is None) and not cfg.data_root:
            raise InputError("no data: set data_root (hybrid train --data DIR) or pass "
                             "train_rooms and val_rooms")
        cache = cfg.cache_dir or None
        rooms = {
            "train": (load_split(cfg.data_root, cfg.train_split, cache)
                      if self.train_rooms is None else list(self.train_rooms)),
            "val": (load_split(cfg.data_root, cfg.val_split, cache)
                    if self.val_rooms is None else list(self.val_rooms)),
        }
        spec = cfg.input_spec()
        augment = cfg.augment if cfg.augment.enabled else None
        out = {}
        for split, group in rooms.items():
            feats = [room_features(room, spec, cache) for room in tqdm(
                group, desc=f"{split} room features", leave=False, unit="room",
                disable=len(group) < 20)]
            common = {"spec": spec, "n_points": cfg.n_points, "loading": cfg.loading,
                      "features": feats}
            if split == "train":
                common.update(augment=augment, seed=cfg.seed)
            else:
                common.update(seed=cfg.val_seed, fixed=True)
            out[f"{split}_room"] = RoomSamples(
                group, samples_per_room=cfg.samples_per_room if split == "train" else 1,
                **common)
            if cfg.sampling == "two_scale":
                out[f"{split}_column"] = RoomSamples(
                    group, kind="column", center_balance=cfg.column_balance,
                    samples_per_room=cfg.columns_per_room if split == "train" else 1, **common)
        if not out["val_room"].taxonomy.same_labels(out["train_room"].taxonomy):
            raise InputError("training and validation rooms use different taxonomies")
        return out

    def _restore(self, model, optimizer, scheduler, taxonomy, spec, steps_per_epoch: int,
                 ctx: D.DistContext) -> tuple[int, list, dict]:
        # load last.pt into the model, optimizer, scheduler and random generators
        path = self.out_dir / "last.pt"
        ckpt = load_checkpoint(path, map_location=ctx.device, model_config=model.config,
                               taxonomy=taxonomy)
        check_input_spec(ckpt.input_spec, spec, path)
        model.load_state_dict(ckpt.model_state)
        optimizer.load_state_dict(ckpt.optimizer_state)
        if ckpt.scheduler_state is not None and "lr_lambdas" in ckpt.scheduler_state:
            scheduler.load_state_dict(ckpt.scheduler_state)
        else:  # saved by an epoch-wise StepLR (or none): go on from the next epoch's first step
            scheduler.last_epoch = ckpt.epoch * steps_per_epoch
            lrs = [base * lr_factor(self.config, scheduler.last_epoch, steps_per_epoch)
                   for base in scheduler.base_lrs]
            for group, lr in zip(optimizer.param_groups, lrs, strict=True):
                group["lr"] = lr
            scheduler._last_lr = lrs  # what get_last_lr() reports
        states = ckpt.rng_state or []
        if len(states) == ctx.world_size:
            set_rng_state(states[ctx.rank])
        else:
            logger.warning("resuming with %d processes instead of %d: random streams are "
                           "reseeded, so the run is not bit-identical", ctx.world_size,
                           len(states))
        logger.info("resuming %s after epoch %d", self.out_dir, ckpt.epoch)
        return ckpt.epoch, ckpt.extra["history"], ckpt.extra["best"]

    def _train_epoch(self, model: torch.nn.Module, loaders: dict[str, DataLoader],
                     optimizer: torch.optim.Optimizer, scheduler: Any, loss_fn: DualTaskLoss,
                     ctx: D.DistContext, epoch: int) -> dict:
        model.train()
        cfg = self.config
        # sums over samples of: total loss, scene term, seg term; then each one's count
        sums = torch.zeros(6, dtype=torch.float64, device=ctx.device)
        iters = {kind: iter(loader) for kind, loader in loaders.items()}
        order = interleave({kind: len(loader) for kind, loader in loaders.items()})
        bar = tqdm(order, desc=f"epoch {epoch + 1}/{cfg.epochs}", leave=False,
                   disable=not ctx.is_main, unit="batch")
        for kind in bar:
            batch = next(iters[kind])
            points = batch["points"].to(ctx.device, non_blocking=True)
            seg = batch["seg"].to(ctx.device, non_blocking=True)
            scene = batch["scene"].to(ctx.device, non_blocking=True)
            if kind == "column":
                scene = None
            elif len(loaders) > 1 and not cfg.room_seg_loss:
                seg = None
            out = loss_fn(model(points), seg, scene)
            optimizer.zero_grad(set_to_none=True)
            out["loss"].backward()
            optimizer.step()
            scheduler.step()
            n = len(points)
            for i, term in enumerate(("loss", "scene", "seg")):
                if term in out:
                    sums[i] += out[term].detach() * n
                    sums[3 + i] += n
            bar.set_postfix(loss=f"{out['loss'].item():.4f}")
        D.all_reduce_sum(sums, ctx)
        row = {"train_loss": float(sums[0]) / max(float(sums[3]), 1.0)}
        for i, task in ((1, "scene"), (2, "seg")):
            if sums[3 + i] > 0:
                row[f"train_loss_{task}"] = float(sums[i]) / float(sums[3 + i])
        return row


def train(config: TrainConfig, out_dir: str | os.PathLike, *, resume: bool = False,
          overwrite: bool = False, train_rooms: Sequence[LabeledCloud] | None = None,
          val_rooms: Sequence[LabeledCloud] | None = None) -> Trainer:
    """Functional form: ``Trainer(config, out_dir, ...).fit(resume=..., overwrite=...)``."""
    return Trainer(config, out_dir, train_rooms=train_rooms,
                   val_rooms=val_rooms).fit(resume=resume, overwrite=overwrite)


def _elapsed_on_all(started: float, ctx: D.DistContext) -> float:
    # seconds since ``started`` as rank 0 measured them, so every rank stops together
    elapsed = torch.tensor([time.perf_counter() - started if ctx.is_main else 0.0],
                           dtype=torch.float64, device=ctx.device)
    return float(D.all_reduce_sum(elapsed, ctx)[0])


def _csv(history: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_COLUMNS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for row in history:
        writer.writerow({k: "" if isinstance(v, float) and math.isnan(v) else v
                         for k, v in row.items()})
    return buf.getvalue()


def _summary(row: dict) -> str:
    keys = ("train_loss", "val_scene_oacc", "val_scene_miou", "val_seg_oacc", "val_seg_miou")
    return ", ".join(f"{k}={row[k]:.4f}" for k in keys if k in row)
