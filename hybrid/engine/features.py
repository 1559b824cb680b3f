"""How a room's points become network input: :class:`InputSpec`, the room frame and
the per-point features.

Network input of a point, ``(3 + F)`` float32 channels:

1. normalised coordinates (:func:`normalize_xyz`): the horizontal origin is the centre
   of the room's box (its axis-aligned bounding box, ``frame="box"``, or its oriented
   one, ``frame="oriented"``); the vertical origin is the floor (lowest point,
   ``normalize="floor"``) or the box centre (``"center"``); with ``scale="unit"`` they
   are divided by the largest distance to the origin (the room fits the unit ball),
   ``scale="none"`` keeps metres. The statistics come from the whole room, never from a
   sample, so training samples and inference chunks of one room share one frame. The
   axes stay the world's: yaw augmentation rotates them.
2. then, in the configured order (:data:`FEATURE_CHANNELS`):

   ``"rgb"`` (3)
       colour / 255.
   ``"room_xyz"`` (3)
       the position in the room's box scaled to [0, 1] per axis (PointNet++'s
       "normalised room coordinates"). In the oriented frame the two horizontal axes are
       those of the minimum-area rectangle around the footprint, the longer one first,
       each pointing to where the points' third moment along it is positive: the values
       do not change when the room is turned about the vertical (tested), so a scan
       need not be axis-aligned. (A room symmetric under a half or quarter turn has no
       preferred direction; its axes then follow the furniture.)
   ``"normals"`` (3)
       unit normals from the covariance of the :data:`NORMAL_K` nearest neighbours
       (:func:`segmentation.estimate_normals`, the estimate region growing uses), always
       estimated from the points, even when the cloud carries normals: a generator's
       exact normals or a sensor's would differ from what a scan without them gets, and
       the model must see the same kind of normal in training and in use. Each is
       turned to face the room's centre line (the vertical through the box centre at
       mid-height), so walls face inwards and floors up.
   ``"height"`` (1)
       metres above the floor, the floor being the :data:`FLOOR_QUANTILE` quantile of
       z (a few stray points under the floor of a real scan do not move it). Metres, not
       normalised units: a table top is 0.75 m high in any room.

Two ways of cutting samples (``sampling``): ``"room"`` draws every sample from the
whole room ([Dual-task]'s setting); ``"two_scale"`` trains and predicts segmentation on
vertical columns of ``column_size`` metres square (every height), cut in the room
frame's horizontal axes from the full-resolution room, and the scene on whole-room
samples (:mod:`hybrid.engine.columns`). A column's coordinates are centred horizontally
on the column; ``room_xyz`` and ``height`` tell it where in the room it stands.
"""

from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from hybrid.config import check_choice
from hybrid.data.cloud import LabeledCloud
from hybrid.errors import CheckpointError, InputError

logger = logging.getLogger(__name__)

#: Input feature groups after the normalised xyz, with their channel counts.
FEATURE_CHANNELS: dict[str, int] = {"rgb": 3, "room_xyz": 3, "normals": 3, "height": 1}
FEATURES: tuple[str, ...] = tuple(FEATURE_CHANNELS)
NORMALIZE_MODES: tuple[str, ...] = ("floor", "center")
SCALE_MODES: tuple[str, ...] = ("unit", "none")
FRAMES: tuple[str, ...] = ("box", "oriented")
SAMPLING_MODES: tuple[str, ...] = ("room", "two_scale")
#: Neighbours of the covariance normals (the point itself included).
NORMAL_K = 16
#: Quantile of z taken as the floor height of the ``height`` feature.
FLOOR_QUANTILE = 0.01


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
    frame : {"box", "oriented"}, default="box"
        The room box: axis-aligned, or the minimum-area rectangle of the footprint
        (rotation-safe ``room_xyz``; see the module docstring).
    sampling : {"room", "two_scale"}, default="room"
        Whole-room samples for both tasks, or columns for segmentation and whole rooms
        for the scene.
    column_size : float, default=2.0
        Side of a column's square, metres (``two_scale`` only).

    Checkpoints written before ``frame``, ``sampling`` and ``column_size`` existed load
    with their defaults, which is what those models were trained with.
    """

    features: tuple[str, ...] = ("rgb", "room_xyz")
    normalize: str = "floor"
    scale: str = "unit"
    frame: str = "box"
    sampling: str = "room"
    column_size: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", tuple(self.features))
        object.__setattr__(self, "column_size", float(self.column_size))
        bad = [f for f in self.features if f not in FEATURES]
        if bad or len(set(self.features)) != len(self.features):
            raise ValueError(f"features must be distinct names from {', '.join(FEATURES)}; "
                             f"got {list(self.features)}")
        for name, options in (("normalize", NORMALIZE_MODES), ("scale", SCALE_MODES),
                              ("frame", FRAMES), ("sampling", SAMPLING_MODES)):
            check_choice(getattr(self, name), name, options)
        if not self.column_size > 0:
            raise ValueError(f"column_size must be > 0 metres, got {self.column_size}")

    @property
    def n_channels(self) -> int:
        """F, the model's ``in_channels`` (feature channels after xyz)."""
        return sum(FEATURE_CHANNELS[f] for f in self.features)

    def channels(self, feature: str) -> slice | None:
        """Columns of ``feature`` in the (3 + F) input, or None when it is not used."""
        if feature not in self.features:
            return None
        start = 3 + sum(FEATURE_CHANNELS[f] for f in self.features[:self.features.index(feature)])
        return slice(start, start + FEATURE_CHANNELS[feature])

    def to_dict(self) -> dict:
        return {"features": list(self.features), "normalize": self.normalize,
                "scale": self.scale, "frame": self.frame, "sampling": self.sampling,
                "column_size": self.column_size}

    @classmethod
    def from_dict(cls, data: dict) -> InputSpec:
        defaults = cls()
        return cls(features=tuple(data["features"]), normalize=data["normalize"],
                   scale=data["scale"], frame=data.get("frame", defaults.frame),
                   sampling=data.get("sampling", defaults.sampling),
                   column_size=data.get("column_size", defaults.column_size))


#: Input-spec fields that fine-tuning (``init_weights``) may change: how samples are
#: drawn (whole-room weights fine-tuned on columns) and the frame's horizontal axes. On an
#: axis-aligned room the oriented frame's axes are the box's, taken in another order or
#: sign, so every channel keeps its meaning and range; a box-frame model fine-tunes to
#: turned rooms from there. The channels, their normalisation and scale must match.
FINE_TUNE_FIELDS = ("sampling", "column_size", "frame")


def check_input_spec(stored: InputSpec, expected: InputSpec, source: str | os.PathLike,
                     ignore: tuple[str, ...] = ()) -> None:
    """Raise :class:`CheckpointError` naming the fields where two input specs differ.

    Parameters
    ----------
    stored : InputSpec
        The spec a checkpoint was trained with.
    expected : InputSpec
        The spec of the data it is about to see.
    source : str or path-like
        The checkpoint, for the message.
    ignore : tuple of str, default=()
        Fields allowed to differ (fine-tuning passes :data:`FINE_TUNE_FIELDS`).
    """
    a, b = stored.to_dict(), expected.to_dict()
    diffs = [f"{k}: checkpoint {a[k]!r} vs data {b[k]!r}" for k in a
             if a[k] != b[k] and k not in ignore]
    if diffs:
        raise CheckpointError(f"checkpoint {source} was trained on other inputs "
                              f"({'; '.join(diffs)}); set the same options or retrain")


@dataclass(frozen=True)
class RoomFrame:
    """A room's box: where its inputs are measured from (see the module docstring).

    Attributes
    ----------
    center : ndarray of shape (2,), float64, metres
        Horizontal centre of the box (world xy): the horizontal origin.
    axes : ndarray of shape (2, 2), float64
        Rows: the box's unit horizontal axes in world xy (the identity for ``"box"``).
    lo, hi : ndarray of shape (2,), float64, metres
        Extent of the footprint along ``axes``, relative to ``center``.
    z_lo, z_hi : float
        Lowest and highest z.
    z_origin : float
        Vertical origin of the normalised coordinates.
    floor : float
        Floor height of the ``height`` feature.
    radius : float
        Divisor of the normalised coordinates (1 for ``scale="none"``).
    """

    center: np.ndarray
    axes: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    z_lo: float
    z_hi: float
    z_origin: float
    floor: float
    radius: float

    @classmethod
    def of(cls, xyz: np.ndarray, spec: InputSpec) -> RoomFrame:
        """The frame of the room ``xyz`` (ndarray (n, 3), metres) under ``spec``."""
        return frame_and_uv(xyz, spec)[0]

    def uv(self, xyz: np.ndarray) -> np.ndarray:
        """Horizontal coordinates along the box axes, metres from the centre, (n, 2)."""
        return _project(np.asarray(xyz, dtype=np.float64)[:, :2] - self.center, self.axes)

    def shift(self, uv: np.ndarray) -> np.ndarray:
        """Normalised-xy offsets (k, 2) float32 of the frame points ``uv`` (k, 2): what
        centres a column at ``uv`` when subtracted from the normalised x, y channels."""
        return (np.asarray(uv, dtype=np.float64) @ self.axes / self.radius).astype(np.float32)


def frame_and_uv(xyz: np.ndarray, spec: InputSpec) -> tuple[RoomFrame, np.ndarray]:
    """The room's frame and every point's ``uv`` (n, 2) float64, computed together (the
    box's extent needs the projections anyway)."""
    xyz = np.asarray(xyz, dtype=np.float64)  # survey coordinates lose cm in float32
    xy = xyz[:, :2]
    axes = _footprint_axes(xy) if spec.frame == "oriented" else np.eye(2)
    mid = xy.mean(axis=0)  # a stable pivot for the projections
    uv = _project(xy - mid, axes)
    plo, phi = uv.min(axis=0), uv.max(axis=0)
    offset = (plo + phi) / 2
    uv -= offset
    z = xyz[:, 2]
    z_lo, z_hi = float(z.min()), float(z.max())
    z_origin = z_lo if spec.normalize == "floor" else (z_lo + z_hi) / 2
    radius = 1.0
    if spec.scale == "unit":  # the axes are orthonormal: |uv| is the horizontal distance
        radius = float(np.sqrt((uv * uv).sum(axis=1) + (z - z_origin) ** 2).max()) or 1.0
    half = (phi - plo) / 2
    frame = RoomFrame(center=mid + offset @ axes, axes=axes, lo=-half, hi=half, z_lo=z_lo,
                      z_hi=z_hi, z_origin=z_origin,
                      floor=float(np.quantile(z, FLOOR_QUANTILE)), radius=radius)
    return frame, uv


def _project(xy: np.ndarray, axes: np.ndarray) -> np.ndarray:
    # xy (n, 2) @ axes.T, written out: a BLAS call for a 2 x 2 product is slower
    if np.array_equal(axes, np.eye(2)):
        return xy.copy()
    return np.stack([xy[:, 0] * axes[0, 0] + xy[:, 1] * axes[0, 1],
                     xy[:, 0] * axes[1, 0] + xy[:, 1] * axes[1, 1]], axis=1)


def _footprint_axes(xy: np.ndarray) -> np.ndarray:
    # rows u, v of the minimum-area rectangle around the points' convex hull (rotating
    # calipers: the best rectangle has a side on a hull edge), longer side first, each
    # signed so that the third moment of the projections is >= 0
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = _hull_candidates(xy)
        hull = hull[ConvexHull(hull).vertices]
    except (QhullError, ValueError):  # collinear or too few points: no area to orient
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    theta = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (e, 2)
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    pu, pv = hull @ u.T, hull @ v.T  # (h, e)
    width, depth = np.ptp(pu, axis=0), np.ptp(pv, axis=0)
    best = int(np.argmin(width * depth))
    axes = np.stack([u[best], v[best]])
    if depth[best] > width[best]:
        axes = axes[::-1]
    proj = _project(xy - xy.mean(axis=0), axes)
    signs = np.where((proj * proj * proj).sum(axis=0) < 0, -1.0, 1.0)  # ** 3: 5x slower
    return axes * signs[:, None]


def _hull_candidates(xy: np.ndarray) -> np.ndarray:
    # Akl-Toussaint: a point strictly inside the polygon of the 8 extreme points (along x,
    # y and both diagonals) is inside the hull, so it cannot be a vertex; dropping those
    # leaves the hull unchanged and spares qhull nearly all of a room's points
    extremes = np.r_[[f(v) for v in (xy[:, 0], xy[:, 1], xy[:, 0] + xy[:, 1],
                                     xy[:, 1] - xy[:, 0]) for f in (np.argmin, np.argmax)]]
    corners = np.unique(xy[extremes], axis=0)
    centre = corners.mean(axis=0)
    # counter-clockwise around the centre
    corners = corners[np.argsort(np.arctan2(*(corners - centre).T[::-1]))]
    if len(corners) < 3:
        return xy
    return xy[~_strictly_inside(xy, corners)]


@numba.njit(cache=True, nogil=True)
def _strictly_inside(xy, polygon):  # pragma: no cover (compiled)
    # strictly left of every edge of the counter-clockwise convex polygon
    inside = np.empty(len(xy), np.bool_)
    n = len(polygon)
    for i in range(len(xy)):
        x, y = xy[i, 0], xy[i, 1]
        inside[i] = True
        for j in range(n):
            ax, ay = polygon[j, 0], polygon[j, 1]
            bx, by = polygon[(j + 1) % n, 0], polygon[(j + 1) % n, 1]
            if (bx - ax) * (y - ay) - (by - ay) * (x - ax) <= 0:
                inside[i] = False
                break
    return inside


def normalize_xyz(xyz: np.ndarray, normalize: str = "floor", scale: str = "unit",
                  frame: str = "box") -> np.ndarray:
    """Room-normalised coordinates (see the module docstring).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres
        The whole room.
    normalize : {"floor", "center"}, default="floor"
    scale : {"unit", "none"}, default="unit"
    frame : {"box", "oriented"}, default="box"

    Returns
    -------
    ndarray of shape (n_points, 3), float32
        Horizontally centred on the box, floor (or box centre) at z = 0, in the unit
        ball when ``scale="unit"``.
    """
    spec = InputSpec(features=(), normalize=normalize, scale=scale, frame=frame)
    return _normalized(np.asarray(xyz, dtype=np.float64), RoomFrame.of(xyz, spec))


def _normalized(xyz: np.ndarray, frame: RoomFrame) -> np.ndarray:
    out = np.empty((len(xyz), 3), np.float64)
    out[:, :2] = xyz[:, :2] - frame.center
    out[:, 2] = xyz[:, 2] - frame.z_origin
    return (out / frame.radius).astype(np.float32)


@dataclass(frozen=True)
class RoomFeatures:
    """The network input of every point of a room and where each point lies in its frame.

    Attributes
    ----------
    inputs : ndarray of shape (n_points, 3 + F), float32
    uv : ndarray of shape (n_points, 2), float32, metres
        Horizontal coordinates along the frame's axes (columns are cut in them).
    frame : RoomFrame
    """

    inputs: np.ndarray
    uv: np.ndarray
    frame: RoomFrame


def room_features(cloud: LabeledCloud, spec: InputSpec,
                  cache_dir: str | os.PathLike | None = None,
                  rows: np.ndarray | None = None) -> RoomFeatures:
    """The network input of every point of ``cloud`` (or of ``rows``) and its frame
    coordinates.

    Parameters
    ----------
    cloud : LabeledCloud
    spec : InputSpec
    cache_dir : path-like, optional
        Where estimated normals are cached (``normals_<hash of xyz>.npy``), so a room's
        normals are computed once.
    rows : ndarray of int, optional
        Only these points' inputs and ``uv`` (in this order); the frame is still the
        whole room's, so they equal the same rows of the whole result.

    Returns
    -------
    RoomFeatures

    Raises
    ------
    InputError
        When ``"rgb"`` is requested and the cloud has no colours.
    """
    xyz = np.asarray(cloud.xyz, dtype=np.float64)
    frame, uv = frame_and_uv(xyz, spec)
    rgb = cloud.rgb
    if rows is not None:  # the frame needs every point; the features only these
        xyz, uv, rgb = xyz[rows], uv[rows], None if rgb is None else rgb[rows]
    parts = [_normalized(xyz, frame)]
    for feature in spec.features:
        if feature == "rgb":
            if rgb is None:
                raise InputError(
                    f"cloud {cloud.name!r} has no colours but the model expects 'rgb' "
                    f"features; give rgb, or use a model trained with features="
                    f"{[f for f in spec.features if f != 'rgb']}"
                )
            parts.append(rgb.astype(np.float32) / 255.0)
        elif feature == "room_xyz":
            z = (xyz[:, 2:] - frame.z_lo) / max(frame.z_hi - frame.z_lo, 1e-9)
            parts.append(np.c_[(uv - frame.lo) / np.maximum(frame.hi - frame.lo, 1e-9), z])
        elif feature == "normals":
            normals = _estimated_normals(cloud.xyz, cache_dir)  # from the whole cloud
            parts.append(_facing_centre(normals if rows is None else normals[rows], xyz, frame))
        else:  # height
            parts.append(xyz[:, 2:] - frame.floor)
    inputs = np.concatenate([p.astype(np.float32, copy=False) for p in parts], axis=1)
    return RoomFeatures(inputs=np.ascontiguousarray(inputs), uv=uv.astype(np.float32),
                        frame=frame)


def room_inputs(cloud: LabeledCloud, spec: InputSpec) -> np.ndarray:
    """``room_features(cloud, spec).inputs``: shape (n_points, 3 + spec.n_channels),
    float32."""
    return room_features(cloud, spec).inputs


def _estimated_normals(xyz: np.ndarray, cache_dir: str | os.PathLike | None) -> np.ndarray:
    # covariance normals of the segmentation package, cached under a hash of the points
    import segmentation

    path = None
    if cache_dir:
        digest = hashlib.blake2b(np.ascontiguousarray(xyz).tobytes(), digest_size=16).hexdigest()
        path = Path(cache_dir) / f"normals_{digest}.npy"
        if path.is_file():
            return np.load(path)
    k = min(NORMAL_K, len(xyz))
    normals, _ = segmentation.estimate_normals(xyz, segmentation.knn(xyz, k)[1])
    if path is not None:
        from hybrid.fileio import write_atomic

        write_atomic(path, lambda p: np.save(p, normals, allow_pickle=False))
        logger.debug("cached normals of %d points in %s", len(xyz), path)
    return normals


def _facing_centre(normals: np.ndarray, xyz: np.ndarray, frame: RoomFrame) -> np.ndarray:
    # flip each normal towards the vertical centre line at mid-height (see module doc)
    to_centre = np.c_[frame.center - xyz[:, :2], (frame.z_lo + frame.z_hi) / 2 - xyz[:, 2]]
    flip = (normals * to_centre).sum(axis=1) < 0
    return np.where(flip[:, None], -normals, normals)
