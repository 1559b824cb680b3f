"""Training samples drawn from labelled rooms: whole-room samples and columns.

``kind="room"``: a sample is ``n_points`` points drawn uniformly without replacement
from a whole room (with replacement only for the missing rest when the room has fewer
points), so every sample sees the entire scene, as scene recognition needs ([Dual-task]
§4.1: 4096 points).

``kind="column"``: a sample is ``n_points`` points of a vertical column of the room
(``spec.column_size`` metres square, every height; :mod:`hybrid.engine.columns`) around
a random point of the room, drawn uniformly or, with ``center_balance``, more often
around points of rare classes; its x, y channels are centred on the column. Two-scale
training trains segmentation on these and the scene on whole-room samples.

The network input of every point is computed once per room
(:func:`hybrid.engine.features.room_features`, described there: normalised xyz, then
``rgb``, ``room_xyz``, ``normals``, ``height`` as the :class:`InputSpec` says).

Labels: ``seg`` per point (-1 = unlabelled, ignored by the loss) and ``scene``: one
label per sample (scene-based loading) or the room's label repeated per point
(point-based loading; [Dual-task] §3.1).

Randomness is explicit and seeded: the sample ``i`` of epoch ``e`` uses
``numpy.random.default_rng([seed, e, i])``, so samples do not depend on worker
processes, the order of access or on resuming.
"""

from __future__ import annotations

import logging
import numbers
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch.utils.data

from hybrid.config import check_choice, check_number
from hybrid.data.cloud import LabeledCloud
from hybrid.engine.columns import center_weights, column_indices, partition, sample_indices
from hybrid.engine.features import (
    FEATURES,
    InputSpec,
    RoomFeatures,
    normalize_xyz,
    room_features,
    room_inputs,
)
from hybrid.engine.losses import WEIGHT_MODES
from hybrid.errors import InputError

__all__ = ["FEATURES", "NEUTRAL_RGB", "SAMPLE_KINDS", "AugmentConfig", "InputSpec",
           "RoomSamples", "augment_points", "load_split", "normalize_xyz", "partition",
           "room_features", "room_inputs", "sample_indices"]

logger = logging.getLogger(__name__)


#: Colour (in [0, 1]) that colour dropout gives a sample: the neutral grey of clouds
#: without colours in the labelling pipeline (128 / 255).
NEUTRAL_RGB = 128 / 255
#: What a :class:`RoomSamples` sample is cut from.
SAMPLE_KINDS: tuple[str, ...] = ("room", "column")


@dataclass
class AugmentConfig:
    """Training-time augmentation of a sample (never applied to validation or inference).

    Applied by :func:`augment_points`, in this order: a rotation about the vertical axis
    (coordinates and normals), an isotropic scale and a clipped Gaussian jitter of the
    coordinates; then on the colours a brightness, contrast and white-balance jitter,
    Gaussian noise, and colour dropout. ``room_xyz`` and ``height`` features are left
    alone (they locate the point in the room, whatever the view). The colour steps make
    a model lean less on a data set's palette (a real scan's colours differ from the
    generator's).

    Parameters
    ----------
    enabled : bool, default=True
        Master switch.
    rotate_z : bool, default=True
        Rotate by an angle drawn uniformly from [0, 2π) about the z axis through the
        room centre (the normalised origin; for a column, the column's centre).
    scale_low, scale_high : float, default=0.8, 1.2
        Isotropic scale factor drawn uniformly from [scale_low, scale_high]; 1, 1
        disables scaling.
    jitter_sigma : float, default=0.01
        Standard deviation of the per-point Gaussian jitter, in normalised units.
    jitter_clip : float, default=0.05
        The jitter is clipped to [-jitter_clip, jitter_clip].
    brightness : float, default=0.0
        A shift drawn uniformly from [-brightness, brightness] is added to every colour
        channel of the sample (colours in [0, 1]); 0 disables it.
    contrast : float, default=0.0
        The sample's colours are scaled about their mean by a factor drawn uniformly
        from [1 - contrast, 1 + contrast].
    white_balance : float, default=0.0
        Each of r, g, b is multiplied by its own gain drawn uniformly from
        [1 - white_balance, 1 + white_balance] (a colour cast).
    color_sigma : float, default=0.05
        Standard deviation of the per-point, per-channel Gaussian noise added to colours
        in [0, 1]; 0 disables it. After the jitter and the noise colours are clipped to
        [0, 1].
    color_dropout : float, default=0.0
        Probability that a whole sample's colours are replaced by :data:`NEUTRAL_RGB`
        (what the pipeline gives a cloud without colours).
    """

    enabled: bool = True
    rotate_z: bool = True
    scale_low: float = 0.8
    scale_high: float = 1.2
    jitter_sigma: float = 0.01
    jitter_clip: float = 0.05
    brightness: float = 0.0
    contrast: float = 0.0
    white_balance: float = 0.0
    color_sigma: float = 0.05
    color_dropout: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < self.scale_low <= self.scale_high:
            raise ValueError(
                f"augment.scale_low/scale_high must satisfy 0 < low <= high, got "
                f"{self.scale_low}, {self.scale_high}"
            )
        for name in ("jitter_sigma", "jitter_clip", "color_sigma", "brightness"):
            if getattr(self, name) < 0:
                raise ValueError(f"augment.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("contrast", "white_balance", "color_dropout"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"augment.{name} must lie in [0, 1], got "
                                 f"{getattr(self, name)}")


def augment_points(points: np.ndarray, rng: np.random.Generator, config: AugmentConfig,
                   spec: InputSpec) -> np.ndarray:
    """Augment one sample (a new array; see :class:`AugmentConfig` for the steps).

    Parameters
    ----------
    points : ndarray of shape (n, 3 + F), float32
        Network input built with ``spec``.
    rng : numpy.random.Generator
    config : AugmentConfig
    spec : InputSpec

    Returns
    -------
    ndarray of shape (n, 3 + F), float32
    """
    out = points.copy()
    if not config.enabled:
        return out
    xyz = out[:, :3]
    if config.rotate_z:
        angle = rng.uniform(0.0, 2 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)
        xyz[:] = xyz @ rot.T
        normals = spec.channels("normals")
        if normals is not None:
            out[:, normals] = out[:, normals] @ rot.T
    xyz *= np.float32(rng.uniform(config.scale_low, config.scale_high))
    if config.jitter_sigma > 0:
        noise = rng.normal(0.0, config.jitter_sigma, xyz.shape)
        xyz += np.clip(noise, -config.jitter_clip, config.jitter_clip).astype(np.float32)
    rgb = spec.channels("rgb")
    if rgb is not None:
        out[:, rgb] = _augment_colors(out[:, rgb], rng, config)
    return out


def _augment_colors(rgb: np.ndarray, rng: np.random.Generator,
                    config: AugmentConfig) -> np.ndarray:
    # (n, 3) colours in [0, 1] -> jittered, noisy, maybe dropped (AugmentConfig's order)
    out = rgb.astype(np.float64)
    if config.contrast > 0:
        mean = out.mean(axis=0)
        out = mean + (out - mean) * rng.uniform(1 - config.contrast, 1 + config.contrast)
    if config.white_balance > 0:
        out = out * rng.uniform(1 - config.white_balance, 1 + config.white_balance, 3)
    if config.brightness > 0:
        out = out + rng.uniform(-config.brightness, config.brightness)
    if config.color_sigma > 0:
        out = out + rng.normal(0.0, config.color_sigma, out.shape)
    out = np.clip(out, 0.0, 1.0)
    if config.color_dropout > 0 and rng.random() < config.color_dropout:
        out[:] = NEUTRAL_RGB
    return out.astype(np.float32)


class RoomSamples(torch.utils.data.Dataset):
    """Seeded samples of labelled rooms, held in memory: whole-room samples or columns.

    Item ``i`` is sample ``i % samples_per_room`` of room ``i // samples_per_room``:
    a dict with ``points`` (n_points, 3 + F) float32, ``seg`` (n_points,) int64,
    ``scene`` () int64 (scene-based loading) or (n_points,) int64 (point-based) and
    ``room`` () int64.

    Parameters
    ----------
    rooms : sequence of LabeledCloud
        Rooms with per-point ``labels`` (the network inputs are computed once and cached).
    spec : InputSpec, default=InputSpec()
    n_points : int, default=4096
    samples_per_room : int, default=1
    loading : {"scene", "point"}, default="scene"
    augment : AugmentConfig or None, default=None
        None: no augmentation (validation).
    seed : int, default=0
    fixed : bool, default=False
        True: the same samples every epoch (validation); False: they change with
        :meth:`set_epoch`.
    kind : {"room", "column"}, default="room"
        Whole-room samples or columns of ``spec.column_size`` metres (module docstring).
    center_balance : {"none", "balanced", "balanced_cbrt"}, default="none"
        How column centres are drawn (:func:`hybrid.engine.columns.center_weights`):
        uniformly over the room's points, or with class weights computed from the
        label counts of all ``rooms``, so rare classes are drawn more often.
    cache_dir : path-like, optional
        Where estimated normals are cached.
    features : sequence of RoomFeatures, optional
        Precomputed inputs of ``rooms`` (e.g. shared by the room and column samples of
        one run); default: computed here.

    Raises
    ------
    InputError
        No rooms, a room without labels, a room whose taxonomy differs from the first
        one's, or an unknown option.
    ValueError
        ``n_points`` or ``samples_per_room`` below 1.
    TypeError
        ``n_points`` or ``samples_per_room`` not an integer.
    """

    def __init__(self, rooms: Sequence[LabeledCloud], *, spec: InputSpec | None = None,
                 n_points: int = 4096, samples_per_room: int = 1, loading: str = "scene",
                 augment: AugmentConfig | None = None, seed: int = 0,
                 fixed: bool = False, kind: str = "room", center_balance: str = "none",
                 cache_dir: str | os.PathLike | None = None,
                 features: Sequence[RoomFeatures] | None = None) -> None:
        rooms = list(rooms)
        if not rooms:
            raise InputError("no rooms to sample from; check the data folder and split name")
        taxonomy = rooms[0].taxonomy
        for room in rooms:
            if room.labels is None:
                raise InputError(f"room {room.name!r} has no point labels; training and "
                                 "evaluation need labelled rooms")
            if not room.taxonomy.same_labels(taxonomy):
                raise InputError(f"room {room.name!r} uses a different taxonomy from room "
                                 f"{rooms[0].name!r}; load all rooms with one taxonomy")
        if loading not in ("scene", "point"):
            raise InputError(f"loading must be 'scene' or 'point', got {loading!r}")
        check_choice(kind, "kind", SAMPLE_KINDS)
        check_choice(center_balance, "center_balance", WEIGHT_MODES)
        n_points = check_number(n_points, "n_points", numbers.Integral, min_val=1)
        samples_per_room = check_number(samples_per_room, "samples_per_room", numbers.Integral,
                                        min_val=1)
        self.rooms = rooms
        self.taxonomy = taxonomy
        self.spec = spec or InputSpec()
        self.n_points = n_points
        self.samples_per_room = samples_per_room
        self.loading = loading
        self.augment = augment
        self.seed = int(seed)
        self.fixed = fixed
        self.kind = kind
        self.epoch = 0
        if features is None:
            features = [room_features(room, self.spec, cache_dir) for room in rooms]
        self.features = list(features)
        if len(self.features) != len(rooms):
            raise InputError(f"{len(self.features)} precomputed features for {len(rooms)} rooms")
        self._centers = [None] * len(rooms)
        if kind == "column":
            counts = self.class_counts()
            self._centers = [center_weights(room.labels, counts, center_balance)
                             for room in rooms]
        logger.debug("cached %d rooms (%d points)", len(rooms), sum(map(len, rooms)))

    def set_epoch(self, epoch: int) -> None:
        """Select the samples of ``epoch`` (ignored when ``fixed``)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.rooms) * self.samples_per_room

    def __getitem__(self, index: int) -> dict[str, np.ndarray]:
        if not 0 <= index < len(self):
            raise IndexError(f"sample {index} out of range for {len(self)} samples")
        r = index // self.samples_per_room
        room, feats = self.rooms[r], self.features[r]
        rng = np.random.default_rng([self.seed, 0 if self.fixed else self.epoch, index])
        if self.kind == "room":
            idx = sample_indices(len(room), self.n_points, rng)
            points = feats.inputs[idx]
        else:
            center = feats.uv[rng.choice(len(room), p=self._centers[r])]
            idx = column_indices(feats.uv, center, self.spec.column_size, self.n_points, rng)
            points = feats.inputs[idx]  # a copy: centring it leaves the cache alone
            points[:, :2] -= feats.frame.shift(center[None])
        if self.augment is not None:
            points = augment_points(points, rng, self.augment, self.spec)
        scene = np.int64(room.scene)
        return {
            "points": points,
            "seg": room.labels[idx],
            "scene": np.full(self.n_points, scene) if self.loading == "point" else scene,
            "room": np.int64(r),
        }

    def class_counts(self) -> np.ndarray:
        """Labelled points per element class over all rooms, shape (n_classes,), int64."""
        labels = np.concatenate([room.labels for room in self.rooms])
        return np.bincount(labels[labels >= 0], minlength=self.taxonomy.n_classes)

    def scene_counts(self) -> np.ndarray:
        """Rooms per scene type, shape (n_scenes,), int64 (unknown scenes not counted)."""
        scenes = np.array([room.scene for room in self.rooms])
        return np.bincount(scenes[scenes >= 0], minlength=self.taxonomy.n_scenes)


def load_split(root: str | os.PathLike, split: str,
               cache_dir: str | os.PathLike | None = None,
               data_format: str = "auto") -> list[LabeledCloud]:
    """All rooms of ``split`` under ``root``, loaded into memory.

    Parameters
    ----------
    root : path-like
        A data set folder in any layout of :func:`hybrid.data.loaders.open_dataset`
        (S3DIS with ``splits.json``, ScanNet, Matterport3D, a PLY folder).
    split : str
    cache_dir : path-like, optional
        Where parsed rooms are cached (npz), so the text is parsed once.
    data_format : str, default="auto"
        The layout; "auto" detects it.

    Raises
    ------
    InputError
        When the split has no rooms (or the folder holds no known layout).
    """
    from hybrid.data.loaders import open_dataset

    data = open_dataset(root, split, data_format=data_format, cache_dir=cache_dir)
    rooms = [data[i] for i in range(len(data))]
    if not rooms:
        raise InputError(f"split {split!r} of {root} has no rooms; check the folder or pick "
                         "another split")
    logger.info("loaded %d %s rooms from %s", len(rooms), split, root)
    return rooms
