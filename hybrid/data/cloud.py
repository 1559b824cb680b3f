"""`LabeledCloud`: the one point container used across `hybrid`.

The geometry packages (`segmentation`, `mrf`, `rules`) take plain arrays; this container
is how `hybrid` carries a scene between loaders, models, the pipeline and writers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.errors import InputError

#: Coordinates beyond this many metres from zero get a local frame (see ``origin``):
#: float32 steps there are 0.06 mm, finer than any scanner's noise.
LOCAL_FRAME_LIMIT = 1000.0


@dataclass
class LabeledCloud:
    """A point cloud with optional colours, normals and labels.

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), float32, metres
        Coordinates; must be finite.
    rgb : ndarray of shape (n_points, 3), uint8, optional
        Colours 0-255.
    normals : ndarray of shape (n_points, 3), float32, optional
        Unit normals (sign-ambiguous).
    labels : ndarray of shape (n_points,), int64, optional
        Element class index into ``taxonomy.classes``; -1 = unlabeled.
    instances : ndarray of shape (n_points,), int64, optional
        Instance id per point; -1 = none.
    scene : int, default=-1
        Scene type index into ``taxonomy.scenes``; -1 = unknown.
    name : str, default=""
        A name for reports (room or file name).
    taxonomy : Taxonomy
        The label space the indices refer to.
    origin : ndarray of shape (3,), float64, metres, optional
        World position of the local frame: world coordinates are ``origin + xyz``.
        Coordinates farther than :data:`LOCAL_FRAME_LIMIT` from zero (georeferenced
        scans, e.g. UTM) are moved, in float64, into a local frame whose origin is
        their minimum corner rounded down to whole metres, before they become float32
        (float32 keeps about 7 digits: 0.5 m steps at 1e7 m). ``origin`` then holds
        the offset; every stage works on the local ``xyz`` and writers add it back.

    Raises
    ------
    InputError
        On wrong shapes, non-finite coordinates or out-of-range labels; the message
        names the field and what was expected.
    """

    xyz: np.ndarray
    rgb: np.ndarray | None = None
    normals: np.ndarray | None = None
    labels: np.ndarray | None = None
    instances: np.ndarray | None = None
    scene: int = -1
    name: str = ""
    taxonomy: Taxonomy = field(default=DEFAULT_TAXONOMY)
    origin: np.ndarray | None = None

    def __post_init__(self) -> None:
        xyz = _as_points(self.xyz, "xyz", None)
        n = len(xyz)
        if n == 0:
            raise InputError(f"cloud {self.name!r} is empty (0 points)")
        if not np.isfinite(xyz).all():
            bad = int((~np.isfinite(xyz).all(axis=1)).sum())
            raise InputError(
                f"cloud {self.name!r} has {bad} points with NaN/inf coordinates; "
                "drop them first (e.g. xyz[np.isfinite(xyz).all(1)])"
            )
        try:
            origin = np.zeros(3) if self.origin is None else np.asarray(self.origin, np.float64)
        except (TypeError, ValueError):
            origin = np.full(1, np.nan)
        if origin.shape != (3,) or not np.isfinite(origin).all():
            raise InputError(f"cloud {self.name!r}: origin must be 3 finite numbers, got "
                             f"{self.origin!r}")
        if np.abs(xyz).max() > LOCAL_FRAME_LIMIT:
            # the shift happens in float64, before the float32 cast loses the digits
            shift = np.floor(xyz.min(axis=0).astype(np.float64))
            xyz = xyz.astype(np.float64) - shift
            origin = origin + shift
        self.xyz = np.ascontiguousarray(xyz, dtype=np.float32)
        self.origin = origin
        if self.rgb is not None:
            rgb = np.asarray(self.rgb)
            if np.issubdtype(rgb.dtype, np.floating):
                if not np.isfinite(rgb).all():
                    raise InputError(f"cloud {self.name!r}: rgb has NaN/inf values")
                # floats in [0, 1] are the Open3D convention; scale them to 0-255
                rgb = rgb * 255.0 if rgb.size and rgb.max() <= 1.0 else rgb
                rgb = np.clip(np.rint(rgb), 0, 255)
            elif rgb.dtype.kind in "iu" and rgb.size and (rgb.min() < 0 or rgb.max() > 255):
                # a plain uint8 cast would wrap 256 -> 0 silently
                raise InputError(
                    f"cloud {self.name!r}: integer rgb must lie in [0, 255], got "
                    f"[{rgb.min()}, {rgb.max()}]; rescale 16-bit colours with rgb // 257"
                )
            self.rgb = _as_points(rgb, "rgb", np.uint8, n)
        if self.normals is not None:
            self.normals = _as_points(self.normals, "normals", np.float32, n)
            if not np.isfinite(self.normals).all():
                raise InputError(f"cloud {self.name!r}: normals have NaN/inf values")
        if self.labels is not None:
            self.labels = _as_ids(self.labels, "labels", n)
            if self.labels.size and (self.labels.min() < -1
                                     or self.labels.max() >= self.taxonomy.n_classes):
                raise InputError(
                    f"cloud {self.name!r}: labels must lie in [-1, "
                    f"{self.taxonomy.n_classes - 1}], got [{self.labels.min()}, "
                    f"{self.labels.max()}]"
                )
        if self.instances is not None:
            self.instances = _as_ids(self.instances, "instances", n)
        self.scene = int(self.scene)
        if not -1 <= self.scene < self.taxonomy.n_scenes:
            raise InputError(
                f"cloud {self.name!r}: scene must lie in [-1, {self.taxonomy.n_scenes - 1}],"
                f" got {self.scene}"
            )

    def __len__(self) -> int:
        return len(self.xyz)

    @property
    def has_origin(self) -> bool:
        """Whether the coordinates are relative to a non-zero ``origin``."""
        return bool(self.origin.any())

    def world_xyz(self) -> np.ndarray:
        """World coordinates ``origin + xyz``, ndarray of shape (n_points, 3), float64."""
        return self.xyz.astype(np.float64) + self.origin

    @property
    def has_colors(self) -> bool:
        return self.rgb is not None

    @property
    def has_labels(self) -> bool:
        return self.labels is not None and bool((self.labels >= 0).any())

    @property
    def scene_name(self) -> str | None:
        return self.taxonomy.scenes[self.scene] if self.scene >= 0 else None

    def degeneracy(self, tolerance: float = 1e-3) -> str | None:
        """Why labeling this cloud is meaningless, or None: all points at one position or
        on one line (the bounding box thinner than ``tolerance`` metres on two axes), so
        there is no surface to segment or classify."""
        extent = np.ptp(self.xyz, axis=0)
        flat = int((extent < tolerance).sum())
        if flat == 3:
            return (f"all {len(self)} points lie at one position (within {tolerance:g} m); "
                    "there is no surface to label")
        if flat == 2:
            return (f"all {len(self)} points lie on one line (within {tolerance:g} m); "
                    "there is no surface to label")
        return None

    def select(self, index: np.ndarray) -> LabeledCloud:
        """A new cloud with the points at ``index`` (boolean mask or integer indices)."""
        def take(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[index]

        return replace(self, xyz=self.xyz[index], rgb=take(self.rgb),
                       normals=take(self.normals), labels=take(self.labels),
                       instances=take(self.instances))

    def __repr__(self) -> str:
        parts = [f"{len(self)} points"]
        parts += [k for k in ("rgb", "normals", "labels", "instances") if getattr(self, k) is not None]
        if self.scene_name:
            parts.append(f"scene={self.scene_name}")
        if self.has_origin:
            parts.append("origin=({:.0f}, {:.0f}, {:.0f})".format(*self.origin))
        return f"LabeledCloud({self.name!r}: {', '.join(parts)})"


def _as_points(a: np.ndarray, what: str, dtype: type | None, n: int | None = None
               ) -> np.ndarray:
    # dtype None: validated but kept as given (xyz, converted after the local frame)
    a = np.asarray(a)
    if a.dtype.kind not in "biuf":
        raise InputError(f"{what} must be numeric, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"{what} must have shape (n_points, 3), got {a.shape}")
    if n is not None and len(a) != n:
        raise InputError(f"{what} has {len(a)} rows but xyz has {n}")
    return a if dtype is None else np.ascontiguousarray(a, dtype=dtype)


def _as_ids(a: np.ndarray, what: str, n: int) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype.kind not in "biuf":
        raise InputError(f"{what} must be integers, got dtype {a.dtype}")
    if a.shape != (n,):
        raise InputError(f"{what} must have shape ({n},), got {a.shape}")
    if np.issubdtype(a.dtype, np.floating):
        if not np.isfinite(a).all() or (a != np.round(a)).any():
            raise InputError(f"{what} must be integers")
    return np.ascontiguousarray(a, dtype=np.int64)
