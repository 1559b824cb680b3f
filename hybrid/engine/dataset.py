"""Whole-scene training samples drawn from labelled rooms.

A sample is ``n_points`` points drawn uniformly without replacement from a whole room
(with replacement only for the missing rest when the room has fewer points), so every
sample sees the entire scene, as scene recognition needs (seed 000 §4.1: 4096 points).

Network input of a point, ``(3 + F)`` float32 channels (:class:`InputSpec`):

1. normalised coordinates (:func:`normalize_xyz`): the horizontal origin is the centre
   of the room's bounding box; the vertical origin is the floor (lowest point,
   ``normalize="floor"``, the default) or the box centre (``"center"``); with
   ``scale="unit"`` (default) they are divided by the largest distance to the origin, so
   the room fits the unit ball; ``scale="none"`` keeps metres. The statistics come from
   the whole room, never from a sample, so training samples and inference chunks of the
   same room share one frame.
2. then, in the configured order, ``"rgb"`` (colour / 255, 3 channels) and
   ``"room_xyz"`` (the position in the room's bounding box scaled to [0, 1] per axis,
   3 channels; the "normalised room coordinates" of PointNet++'s S3DIS input).

Labels: ``seg`` per point (-1 = unlabelled, ignored by the loss) and ``scene``: one
label per sample (scene-based loading) or the room's label repeated per point
(point-based loading; seed 000 §3.1).

Randomness is explicit and seeded: the sample ``i`` of epoch ``e`` uses
``numpy.random.default_rng([seed, e, i])``, so samples do not depend on worker
processes, the order of access or on resuming.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch.utils.data

from hybrid.data.cloud import LabeledCloud
from hybrid.errors import InputError

logger = logging.getLogger(__name__)

#: Input features after the normalised xyz, each 3 channels.
FEATURES: tuple[str, ...] = ("rgb", "room_xyz")
NORMALIZE_MODES: tuple[str, ...] = ("floor", "center")
SCALE_MODES: tuple[str, ...] = ("unit", "none")


@dataclass(frozen=True)
class InputSpec:
    """How a room's points become network input; stored in every checkpoint.

    Parameters
    ----------
    features : tuple of str, default=("rgb", "room_xyz")
        Feature groups after the normalised xyz, from :data:`FEATURES`.
    normalize : {"floor", "center"}, default="floor"
        Vertical origin of :func:`normalize_xyz`.
    scale : {"unit", "none"}, default="unit"
        Scaling of :func:`normalize_xyz`.
    """

    features: tuple[str, ...] = ("rgb", "room_xyz")
    normalize: str = "floor"
    scale: str = "unit"

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", tuple(self.features))
        bad = [f for f in self.features if f not in FEATURES]
        if bad or len(set(self.features)) != len(self.features):
            raise ValueError(f"features must be distinct names from {', '.join(FEATURES)}; "
                             f"got {list(self.features)}")
        if self.normalize not in NORMALIZE_MODES:
            raise ValueError(f"normalize must be one of {', '.join(NORMALIZE_MODES)}; "
                             f"got {self.normalize!r}")
        if self.scale not in SCALE_MODES:
            raise ValueError(f"scale must be one of {', '.join(SCALE_MODES)}; got {self.scale!r}")

    @property
    def num_channels(self) -> int:
        """F, the model's ``in_channels`` (feature channels after xyz)."""
        return 3 * len(self.features)

    def channels(self, feature: str) -> slice | None:
        """Columns of ``feature`` in the (3 + F) input, or None when it is not used."""
        if feature not in self.features:
            return None
        start = 3 + 3 * self.features.index(feature)
        return slice(start, start + 3)

    def to_dict(self) -> dict:
        return {"features": list(self.features), "normalize": self.normalize,
                "scale": self.scale}

    @classmethod
    def from_dict(cls, data: dict) -> InputSpec:
        return cls(features=tuple(data["features"]), normalize=data["normalize"],
                   scale=data["scale"])


@dataclass
class AugmentConfig:
    """Training-time augmentation of a sample (never applied to validation or inference).

    Applied by :func:`augment_points`, in this order, to the normalised coordinates:
    a rotation about the vertical axis, an isotropic scale, a clipped Gaussian jitter;
    then Gaussian noise on the colours. ``room_xyz`` features are left alone (they
    locate the point in the room, whatever the view).

    Parameters
    ----------
    enabled : bool, default=True
        Master switch.
    rotate_z : bool, default=True
        Rotate by an angle drawn uniformly from [0, 2π) about the z axis through the
        room centre (the normalised origin).
    scale_low, scale_high : float, default=0.8, 1.2
        Isotropic scale factor drawn uniformly from [scale_low, scale_high]; 1, 1
        disables scaling.
    jitter_sigma : float, default=0.01
        Standard deviation of the per-point Gaussian jitter, in normalised units.
    jitter_clip : float, default=0.05
        The jitter is clipped to [-jitter_clip, jitter_clip].
    color_sigma : float, default=0.05
        Standard deviation of the per-point, per-channel Gaussian noise added to colours
        in [0, 1] (the result is clipped to [0, 1]); 0 disables it.
    """

    enabled: bool = True
    rotate_z: bool = True
    scale_low: float = 0.8
    scale_high: float = 1.2
    jitter_sigma: float = 0.01
    jitter_clip: float = 0.05
    color_sigma: float = 0.05

    def __post_init__(self) -> None:
        if not 0 < self.scale_low <= self.scale_high:
            raise ValueError(
                f"augment.scale_low/scale_high must satisfy 0 < low <= high, got "
                f"{self.scale_low}, {self.scale_high}"
            )
        for name in ("jitter_sigma", "jitter_clip", "color_sigma"):
            if getattr(self, name) < 0:
                raise ValueError(f"augment.{name} must be >= 0, got {getattr(self, name)}")


def normalize_xyz(xyz: np.ndarray, normalize: str = "floor", scale: str = "unit") -> np.ndarray:
    """Room-normalised coordinates (see the module docstring).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres
        The whole room.
    normalize : {"floor", "center"}, default="floor"
    scale : {"unit", "none"}, default="unit"

    Returns
    -------
    ndarray of shape (n_points, 3), float32
        Horizontally centred on the bounding box, floor (or box centre) at z = 0,
        in the unit ball when ``scale="unit"``.
    """
    xyz = np.asarray(xyz, dtype=np.float64)  # float64: survey coordinates lose cm in float32
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    origin = (lo + hi) / 2
    if normalize == "floor":
        origin[2] = lo[2]
    out = xyz - origin
    if scale == "unit":
        radius = float(np.sqrt((out * out).sum(axis=1).max()))
        out /= radius if radius > 0 else 1.0
    return out.astype(np.float32)


def room_inputs(cloud: LabeledCloud, spec: InputSpec) -> np.ndarray:
    """The network input of every point of ``cloud``.

    Parameters
    ----------
    cloud : LabeledCloud
    spec : InputSpec

    Returns
    -------
    ndarray of shape (n_points, 3 + spec.num_channels), float32

    Raises
    ------
    InputError
        When ``"rgb"`` is requested and the cloud has no colours.
    """
    parts = [normalize_xyz(cloud.xyz, spec.normalize, spec.scale)]
    for feature in spec.features:
        if feature == "rgb":
            if cloud.rgb is None:
                raise InputError(
                    f"cloud {cloud.name!r} has no colours but the model expects 'rgb' "
                    f"features; give rgb, or use a model trained with features="
                    f"{[f for f in spec.features if f != 'rgb']}"
                )
            parts.append(cloud.rgb.astype(np.float32) / 255.0)
        else:  # room_xyz
            lo, hi = cloud.xyz.min(axis=0), cloud.xyz.max(axis=0)
            parts.append(((cloud.xyz - lo) / np.maximum(hi - lo, 1e-9)).astype(np.float32))
    return np.ascontiguousarray(np.concatenate(parts, axis=1), dtype=np.float32)


def sample_indices(n_total: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """``n_points`` indices into ``n_total`` points, uniform over the whole room.

    Without replacement when ``n_total >= n_points``; otherwise every point once (in a
    random order) followed by ``n_points - n_total`` draws with replacement.

    Returns
    -------
    ndarray of shape (n_points,), int64
    """
    perm = rng.permutation(n_total)
    if n_total >= n_points:
        return perm[:n_points]
    return np.concatenate([perm, rng.integers(0, n_total, n_points - n_total)])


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
    xyz *= np.float32(rng.uniform(config.scale_low, config.scale_high))
    if config.jitter_sigma > 0:
        noise = rng.normal(0.0, config.jitter_sigma, xyz.shape)
        xyz += np.clip(noise, -config.jitter_clip, config.jitter_clip).astype(np.float32)
    rgb = spec.channels("rgb")
    if rgb is not None and config.color_sigma > 0:
        noisy = out[:, rgb] + rng.normal(0.0, config.color_sigma, (len(out), 3))
        out[:, rgb] = np.clip(noisy, 0.0, 1.0)
    return out


class RoomSamples(torch.utils.data.Dataset):
    """Seeded whole-scene samples of labelled rooms, held in memory.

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

    Raises
    ------
    InputError
        No rooms, a room without labels, or a room whose taxonomy differs from the
        first one's.
    """

    def __init__(self, rooms: Sequence[LabeledCloud], *, spec: InputSpec | None = None,
                 n_points: int = 4096, samples_per_room: int = 1, loading: str = "scene",
                 augment: AugmentConfig | None = None, seed: int = 0,
                 fixed: bool = False) -> None:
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
        if n_points < 1 or samples_per_room < 1:
            raise InputError(f"n_points and samples_per_room must be >= 1, got {n_points}, "
                             f"{samples_per_room}")
        self.rooms = rooms
        self.taxonomy = taxonomy
        self.spec = spec or InputSpec()
        self.n_points = int(n_points)
        self.samples_per_room = int(samples_per_room)
        self.loading = loading
        self.augment = augment
        self.seed = int(seed)
        self.fixed = fixed
        self.epoch = 0
        self._inputs = [room_inputs(room, self.spec) for room in rooms]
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
        room = self.rooms[r]
        rng = np.random.default_rng([self.seed, 0 if self.fixed else self.epoch, index])
        idx = sample_indices(len(room), self.n_points, rng)
        points = self._inputs[r][idx]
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
        """Labelled points per element class over all rooms, shape (num_classes,), int64."""
        labels = np.concatenate([room.labels for room in self.rooms])
        return np.bincount(labels[labels >= 0], minlength=self.taxonomy.num_classes)

    def scene_counts(self) -> np.ndarray:
        """Rooms per scene type, shape (num_scenes,), int64 (unknown scenes not counted)."""
        scenes = np.array([room.scene for room in self.rooms])
        return np.bincount(scenes[scenes >= 0], minlength=self.taxonomy.num_scenes)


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
