"""Training configuration: :class:`TrainConfig` (its nested :class:`AugmentConfig` lives in
:mod:`hybrid.engine.dataset`, beside the code it configures).

Defaults are the paper's training setup ([Dual-task] §4.1): 4096 points per sample
drawn from whole rooms, batch 24, Adam with learning rate 1e-3 and weight decay 1e-4,
50 epochs, loss ``k1·CE(scene) + k2·CE(seg)`` with ``k1 = k2 = 1``, the
single-task-optimum storage strategy, a checkpoint every 5 epochs and scene-based
loading. ``sampling="two_scale"`` trains segmentation on columns instead (see
:class:`TrainConfig`).

A config is read with :func:`hybrid.config.load_config` (defaults, then a YAML/JSON
file, then ``key=value`` overrides such as ``epochs=10`` or ``augment.scale_low=0.9``)
and saved beside the checkpoints as ``config.yaml``.

>>> from hybrid.engine.config import TrainConfig
>>> cfg = TrainConfig(epochs=2, n_points=1024)
>>> cfg.input_spec().n_channels
6
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

from hybrid.config import check_choice, check_number
from hybrid.engine.dataset import AugmentConfig, InputSpec
from hybrid.engine.losses import LOSS_VARIANTS, WEIGHT_MODES
from hybrid.engine.precision import MATMUL_PRECISIONS

#: Storage strategies of [Dual-task] §3.2 (4): which validation results save ``best.pt``.
STORAGE_STRATEGIES: tuple[str, ...] = ("single_task", "full_task")
#: Loading modes of [Dual-task] §3.1: one scene label per sample, or one per point.
LOADING_MODES: tuple[str, ...] = ("scene", "point")
#: Learning-rate schedules (after the optional linear warm-up).
LR_SCHEDULES: tuple[str, ...] = ("step", "cosine")


@dataclass
class TrainConfig:
    """Everything that defines a training run.

    Parameters
    ----------
    model : str or dict, default="dual_task_pointnet2"
        A registry model type, or a full model config ``{"type": name, **kwargs}`` for
        :func:`hybrid.models.registry.build_model` (on the command line:
        ``'model={type: pointnet2_seg_ssg}'``; a whole value, not a section, because each
        type has its own options). ``n_classes``, ``n_scenes`` and ``in_channels``
        are filled in from the taxonomy and the input features (giving them with other
        values is an error); point-based loading adds ``point_scene: true``.
    data_root : str, default=""
        Folder of rooms in the S3DIS layout (``hybrid train --data`` sets it).
    train_split, val_split : str, default="train", "val"
        Splits of ``data_root`` to train and validate on.
    cache_dir : str, default=""
        Folder where parsed rooms are cached as npz ("" = no cache).
    loading : {"scene", "point"}, default="scene"
        Scene-based loading (one scene label per sample, the model's ``scene_logits``)
        or point-based loading (a scene label per point, the model's
        ``point_scene_logits``; the predicted scene is the argmax of the mean per-point
        probability).
    n_points : int, default=4096
        Points per training sample (whole-room samples and columns alike).
    samples_per_room : int, default=1
        Whole-room samples drawn from every training room per epoch.
    sampling : {"room", "two_scale"}, default="room"
        ``"room"``: every sample is drawn from the whole room, for both tasks
        ([Dual-task]'s setting). ``"two_scale"``: segmentation trains on columns of
        ``column_size`` metres (every height, ``columns_per_room`` per room and epoch),
        the scene on whole-room samples; an epoch interleaves column batches and
        whole-room batches evenly (each batch one optimiser step). A column batch's loss
        is ``k2·L_seg``; a whole-room batch's is ``k1·L_scene`` (plus ``k2·L_seg`` with
        ``room_seg_loss``): the segmentation head learns the density it meets at
        inference (columns), the scene head the whole rooms it is asked about. A model
        without a scene branch sees column batches only, one without a segmentation
        branch whole-room batches only. Validation scores segmentation on fixed columns
        and the scene on fixed whole-room samples.
    column_size : float, default=2.0
        Side of a column's square, metres.
    columns_per_room : int, default=4
        Column samples per training room per epoch (``two_scale``).
    column_balance : {"none", "balanced", "balanced_cbrt"}, default="none"
        How column centres are drawn: uniformly over the room's points, or with the
        class weights of ``seg_weights``' modes, so columns around rare classes are
        drawn more often (:func:`hybrid.engine.columns.center_weights`).
    room_seg_loss : bool, default=False
        ``two_scale``: whole-room batches also train segmentation.
    features : list of str, default=["rgb", "room_xyz"]
        Input features after the 3 normalised coordinates: ``"rgb"`` (colour / 255),
        ``"room_xyz"`` (position in the room's box, in [0, 1]), ``"normals"``
        (covariance normals facing the room centre) and ``"height"`` (metres above
        the floor); see :mod:`hybrid.engine.features`. The default gives PointNet++'s
        9-channel S3DIS input (``in_channels=6``).
    normalize : {"floor", "center"}, default="floor"
        Vertical origin: the room's lowest point or its box centre (the horizontal
        origin is always the box centre).
    scale : {"unit", "none"}, default="unit"
        ``"unit"`` divides by the largest distance from the origin (coordinates in the
        unit ball); ``"none"`` keeps metres.
    frame : {"box", "oriented"}, default="box"
        The room box of ``room_xyz`` and of the columns: axis-aligned, or the
        minimum-area rectangle of the footprint, which makes ``room_xyz`` the same
        whatever the room's yaw (for scans that are not axis-aligned).
    augment : AugmentConfig
        Training augmentation.
    batch_size : int, default=24
    epochs : int, default=50
    lr : float, default=1e-3
        Adam learning rate.
    weight_decay : float, default=1e-4
        Adam weight decay (L2 added to the gradient, as ``torch.optim.Adam`` does).
    lr_schedule : {"step", "cosine"}, default="step"
        ``"step"``: multiply the learning rate by ``lr_gamma`` every ``lr_step`` epochs
        (``lr_step=0``: constant). ``"cosine"``: from ``lr`` down to ``lr_min`` over the
        epochs after the warm-up, along half a cosine, updated every step.
    lr_step : int, default=0
    lr_gamma : float, default=0.7
    lr_min : float, default=0.0
        Final learning rate of the cosine schedule.
    warmup_epochs : float, default=0.0
        Linear warm-up from ``lr / warmup steps`` to ``lr`` over this many epochs
        (fractions allowed), updated every step; then the schedule.
    k1, k2 : float, default=1.0
        Weights of the scene and segmentation losses, each in [0, 1].
    loss : {"ce", "nll", "ce+nll"}, default="ce"
        Loss variant of the ablation, see :mod:`hybrid.engine.losses`.
    seg_weights, scene_weights : {"none", "balanced", "balanced_cbrt"} or list of float, \
default="none"
        Class weights of the two cross-entropies, computed from the training rooms' label
        counts (:func:`hybrid.engine.losses.class_weights`).
    init_weights : str, default=""
        Fine-tuning: a checkpoint whose model weights start the run (its model config
        and taxonomy must match this run's); the optimiser, schedule and epochs start
        afresh. Empty: random initialisation from ``seed``.
    storage : {"single_task", "full_task"}, default="single_task"
        When ``best.pt`` is saved: when any active task's validation mIoU beats its own
        best so far (single-task optimum), or only when all of them do (full-task).
    save_every : int, default=5
        Also save ``epoch_XXXX.pt`` every this many epochs (0: never).
    time_limit_s : float, default=0.0
        Stop after the first epoch that ends this many seconds after the run (or the
        resumed run) started, checkpoints written as after any epoch; 0: no limit. Runs
        for a wall-clock budget (the sampling benchmark) use it; ``--resume`` with
        more time continues them.
    seed : int, default=0
        Seeds model initialisation, sampling, augmentation and shuffling.
    val_seed : int, default=12345
        Seed of the fixed validation samples (identical every epoch).
    device : str, default="auto"
        ``"auto"`` (CUDA when available, else CPU), ``"cpu"``, ``"cuda"`` or ``"cuda:K"``.
    num_workers : int, default=0
        DataLoader worker processes.
    deterministic : bool, default=True
        Ask torch for deterministic algorithms (warn-only) and disable cuDNN autotuning.
    matmul_precision : {"highest", "high", "medium"}, default="highest"
        Float32 matrix-product precision while training
        (:mod:`hybrid.engine.precision`): ``"medium"`` multiplies in bfloat16 where the
        CPU has a fast path (AMX / AVX-512 BF16), ``"high"`` allows TF32 on CUDA.
    """

    model: Any = "dual_task_pointnet2"
    data_root: str = ""
    train_split: str = "train"
    val_split: str = "val"
    cache_dir: str = ""
    loading: str = "scene"
    n_points: int = 4096
    samples_per_room: int = 1
    sampling: str = "room"
    column_size: float = 2.0
    columns_per_room: int = 4
    column_balance: str = "none"
    room_seg_loss: bool = False
    features: list = field(default_factory=lambda: ["rgb", "room_xyz"])
    normalize: str = "floor"
    scale: str = "unit"
    frame: str = "box"
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    batch_size: int = 24
    epochs: int = 50
    lr: float = 1e-3
    weight_decay: float = 1e-4
    lr_schedule: str = "step"
    lr_step: int = 0
    lr_gamma: float = 0.7
    lr_min: float = 0.0
    warmup_epochs: float = 0.0
    k1: float = 1.0
    k2: float = 1.0
    loss: str = "ce"
    seg_weights: Any = "none"
    scene_weights: Any = "none"
    init_weights: str = ""
    storage: str = "single_task"
    save_every: int = 5
    time_limit_s: float = 0.0
    seed: int = 0
    val_seed: int = 12345
    device: str = "auto"
    num_workers: int = 0
    deterministic: bool = True
    matmul_precision: str = "highest"

    def __post_init__(self) -> None:
        self.model_spec()  # validates the model entry
        self.features = list(self.features)
        for name, options in (("loading", LOADING_MODES), ("loss", LOSS_VARIANTS),
                              ("storage", STORAGE_STRATEGIES),
                              ("matmul_precision", MATMUL_PRECISIONS),
                              ("lr_schedule", LR_SCHEDULES), ("column_balance", WEIGHT_MODES)):
            check_choice(getattr(self, name), name, options)
        for name, (kind, low, high, bounds) in _RANGES.items():
            setattr(self, name, check_number(getattr(self, name), name, kind, min_val=low,
                                             max_val=high, include_boundaries=bounds))
        if self.lr_min > self.lr:
            raise ValueError(f"lr_min must be <= lr, got lr_min={self.lr_min}, lr={self.lr}")
        for name in ("seg_weights", "scene_weights"):
            value = getattr(self, name)
            if isinstance(value, str):
                check_choice(value, name, WEIGHT_MODES)
            elif not isinstance(value, list | tuple):
                raise ValueError(f"{name} must be one of {', '.join(WEIGHT_MODES)} or a list of "
                                 f"floats, got {value!r}")
        self.input_spec()  # validates features, normalize, scale, frame, sampling

    def model_spec(self) -> dict:
        """``model`` as a config dict with a ``"type"`` key (a new dict)."""
        if isinstance(self.model, str):
            return {"type": self.model}
        if not isinstance(self.model, dict) or "type" not in self.model:
            raise ValueError(f"model must be a model type name or a mapping with a 'type' "
                             f"key, got {self.model!r}")
        return dict(self.model)

    def input_spec(self) -> InputSpec:
        """How rooms become network inputs (stored in checkpoints, used by inference)."""
        return InputSpec(features=tuple(self.features), normalize=self.normalize,
                         scale=self.scale, frame=self.frame, sampling=self.sampling,
                         column_size=self.column_size)


#: (type, minimum, maximum, included bounds) of the numeric options; k1, k2 weight the
#: two losses of [Dual-task] eq. 1.
_RANGES: dict[str, tuple[type, float, float | None, str]] = {
    **{name: (numbers.Integral, 1, None, "both")
       for name in ("n_points", "samples_per_room", "columns_per_room", "batch_size",
                    "epochs")},
    **{name: (numbers.Integral, 0, None, "both")
       for name in ("lr_step", "save_every", "num_workers", "seed", "val_seed")},
    "lr": (numbers.Real, 0.0, None, "neither"), "lr_gamma": (numbers.Real, 0.0, None, "neither"),
    **{name: (numbers.Real, 0.0, None, "both")
       for name in ("weight_decay", "lr_min", "warmup_epochs", "time_limit_s")},
    "k1": (numbers.Real, 0.0, 1.0, "both"), "k2": (numbers.Real, 0.0, 1.0, "both"),
}


__all__ = ["AugmentConfig", "TrainConfig", "STORAGE_STRATEGIES", "LOADING_MODES",
           "LR_SCHEDULES"]
