"""S3DIS rooms: ``Area_N/<roomtype>_<k>/Annotations/<class>_<k>.txt`` (rows ``x y z r g b``).

The reader takes labels from the annotation file names (through an editable class map),
one instance per file, and the scene from the room folder's type (through a scene map).
It repairs the dataset's known defects instead of failing on them:

* ``Area_5/hallway_6/Annotations/ceiling_1.txt`` line 180389 has a NUL byte where a
  space belongs (``185\\x00187``); NUL bytes become spaces.
* Other stray control bytes (``103.0\\x100000`` in Area_5/office_19, ``-9.1\\x160`` in
  Area_3/hallway_2) are deleted.
* Lines that still do not hold six numbers are dropped, with a warning giving the count.
* Annotation files not named ``<class>_<k>.txt`` (the duplicate
  ``Area_5/office_36/Annotations/wall_3 (1).txt``) are skipped with a warning.

Parsed rooms can be cached as ``.npz`` (``cache_dir``), keyed by the room's path and the
size and mtime of every annotation file, so a text file is parsed once. The cache holds
the parsed text only; class and scene maps are applied on every read, so editing a map
never needs a cache flush.

The writer (:func:`write_s3dis_room`) produces the same layout, which is how the
synthetic benchmark is stored and read back through this very loader.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import format_rows
from hybrid.data.loaders.splits import split_rooms
from hybrid.data.taxonomy import (
    DEFAULT_TAXONOMY,
    S3DIS_CLASS_MAP,
    S3DIS_SCENE_MAP,
    Taxonomy,
    map_names,
)
from hybrid.errors import InputError
from hybrid.fileio import write_atomic

log = logging.getLogger(__name__)

#: ``<class>_<k>`` annotation file stems and ``<roomtype>_<k>`` room folder names.
_NAME_RE = re.compile(r"^(?P<kind>.+)_(?P<k>\d+)$")
_CACHE_VERSION = 1
_COLUMNS = 6  # x y z r g b


def write_s3dis_room(room_dir: str | os.PathLike, cloud: LabeledCloud) -> Path:
    """Write a labeled cloud as one S3DIS room.

    Writes ``<room_dir>/<room>.txt`` (every point, ``x y z r g b``) and one
    ``<room_dir>/Annotations/<class>_<k>.txt`` per instance, where ``<room>`` is the
    folder name, ``<class>`` the taxonomy class name and ``k`` counts the instances of a
    class from 1 (in increasing instance id). Each file is written atomically; stale
    annotation files from an earlier write of the same room are removed.

    Parameters
    ----------
    room_dir : path
        The room folder, named ``<roomtype>_<k>`` (e.g. ``Area_1/office_3``) so that
        :func:`read_s3dis_room` recovers the scene from the name.
    cloud : LabeledCloud
        Must have ``labels``. ``instances`` split a class into files (all points of a
        class form one instance when it is None; points with instance -1 form one
        instance per class). ``rgb`` defaults to black when absent.

    Returns
    -------
    Path
        ``room_dir``.

    Notes
    -----
    Coordinates are written with 3 decimals (millimetres), colours as integers. Points
    are written grouped by annotation file, so reading the room back returns them in
    that order, not the cloud's. Unlabeled points (-1) go to ``<room>.txt`` only (S3DIS
    has no file for them) and a warning says how many.

    Raises
    ------
    InputError
        If ``cloud`` is not a LabeledCloud or has no labels.
    """
    if not isinstance(cloud, LabeledCloud):
        raise InputError(f"write_s3dis_room needs a LabeledCloud, got {type(cloud).__name__}")
    if cloud.labels is None:
        raise InputError(
            f"cloud {cloud.name!r} has no labels; S3DIS stores points per labeled "
            "instance, so set cloud.labels (use -1 for unlabeled points)"
        )
    room_dir = Path(room_dir)
    n = len(cloud)
    labels = cloud.labels
    instances = cloud.instances if cloud.instances is not None else np.zeros(n, np.int64)
    rgb = cloud.rgb if cloud.rgb is not None else np.zeros((n, 3), np.uint8)

    labeled = np.flatnonzero(labels >= 0)
    span = int(instances.max()) + 2  # instance -1 .. max -> 0 .. span-1
    key = labels[labeled] * span + (instances[labeled] + 1)
    groups, inverse = np.unique(key, return_inverse=True)
    order = np.concatenate([labeled[np.argsort(inverse, kind="stable")],
                            np.flatnonzero(labels < 0)])
    text, offsets = format_rows(np.column_stack([cloud.xyz, rgb])[order], [3, 3, 3, 0, 0, 0])

    group_labels = groups // span
    k = np.arange(len(groups)) - np.searchsorted(group_labels, group_labels) + 1
    bounds = np.concatenate([[0], np.cumsum(np.bincount(inverse, minlength=len(groups)))])
    names = [f"{cloud.taxonomy.classes[c]}_{j}.txt" for c, j in zip(group_labels, k, strict=True)]

    ann_dir = room_dir / "Annotations"
    ann_dir.mkdir(parents=True, exist_ok=True)
    stale = {p.name for p in ann_dir.glob("*.txt")} - set(names)
    for name in sorted(stale):
        log.info("removing stale annotation file %s", ann_dir / name)
        (ann_dir / name).unlink()
    for name, lo, hi in zip(names, bounds[:-1], bounds[1:], strict=True):
        chunk = text[offsets[lo]:offsets[hi]]
        write_atomic(ann_dir / name, lambda p, chunk=chunk: p.write_bytes(chunk))
    write_atomic(room_dir / f"{room_dir.name}.txt", lambda p: p.write_bytes(text))
    if len(labeled) < n:
        log.warning("%s: %d unlabeled points written to %s.txt only (no annotation file)",
                    room_dir, n - len(labeled), room_dir.name)
    log.debug("wrote %s: %d points, %d annotation files", room_dir, n, len(names))
    return room_dir


def read_s3dis_room(
    room_dir: str | os.PathLike,
    class_map: Mapping[str, str | None] = S3DIS_CLASS_MAP,
    scene_map: Mapping[str, str | None] = S3DIS_SCENE_MAP,
    taxonomy: Taxonomy = DEFAULT_TAXONOMY,
    cache_dir: str | os.PathLike | None = None,
) -> LabeledCloud:
    """Read one S3DIS room from its ``Annotations`` folder.

    Parameters
    ----------
    room_dir : path
        ``.../Area_N/<roomtype>_<k>``, holding ``Annotations/<class>_<k>.txt``.
    class_map : mapping, default=S3DIS_CLASS_MAP
        Annotation class name -> taxonomy class (None = unlabeled, label -1).
    scene_map : mapping, default=S3DIS_SCENE_MAP
        Room type -> taxonomy scene (None = unknown scene, -1).
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY
    cache_dir : path, optional
        Folder for parsed-room ``.npz`` caches; None parses the text every time.

    Returns
    -------
    LabeledCloud
        ``labels`` from the file names, ``instances`` = index of the annotation file
        (sorted by class name, then ``k``), ``scene`` from the folder name and
        ``name`` = ``"Area_N/<room>"``. Points come file by file in that order.

    Raises
    ------
    InputError
        If the folder has no ``Annotations`` folder or no usable annotation file.

    Notes
    -----
    Names absent from a map are logged as warnings (with their point counts) and get
    label/scene -1; they are never dropped. Names mapped to None are logged at info.
    """
    room_dir = Path(room_dir)
    files = _annotation_files(room_dir)
    xyz, rgb, file_index = _parsed_room(room_dir, files, cache_dir)
    classes = [_NAME_RE.match(f.stem)["kind"] for f in files]

    file_labels, unmapped = map_names(classes, class_map, taxonomy.classes)
    counts = np.bincount(file_index, minlength=len(files))
    if unmapped:
        missing = {c: int(counts[[i for i, n in enumerate(classes) if n == c]].sum())
                   for c in sorted(unmapped)}
        log.warning("%s: classes not in the class map (labelled -1): %s; add them to "
                    "class_map", room_dir, ", ".join(f"{c} ({m} pts)" for c, m in missing.items()))
    room_type = _room_type(room_dir.name)
    (scene,), unmapped_scene = map_names([room_type], scene_map, taxonomy.scenes)
    if unmapped_scene:
        log.warning("%s: room type %r is not in the scene map (scene -1); add it to scene_map",
                    room_dir, room_type)
    elif scene < 0:
        log.info("%s: room type %r maps to no scene (scene -1)", room_dir, room_type)
    return LabeledCloud(
        xyz=xyz, rgb=rgb, labels=file_labels[file_index], instances=file_index,
        scene=int(scene), name=f"{room_dir.parent.name}/{room_dir.name}", taxonomy=taxonomy,
    )


class S3DISDataset(Sequence[LabeledCloud]):
    """The rooms of an S3DIS-layout tree, read lazily.

    Parameters
    ----------
    root : path
        Folder holding ``Area_N/<room>/Annotations``.
    areas : iterable of int or str, optional
        Areas to keep (``1`` or ``"Area_1"``); None keeps all.
    split : str, optional
        Name of a split in ``root/splits.json`` (``{"train": ["Area_1/office_3", ...],
        "val": [...], "test": [...]}``); None keeps all rooms.
    class_map, scene_map, taxonomy, cache_dir
        Passed to :func:`read_s3dis_room`.

    Attributes
    ----------
    rooms : list of str
        Room ids ``"Area_N/<room>"``, in area then natural room order.

    Examples
    --------
    >>> ds = S3DISDataset("data/s3dis", areas=[1, 2], cache_dir="cache")  # doctest: +SKIP
    >>> cloud = ds[0]; ds.rooms[:2]                                      # doctest: +SKIP
    ['Area_1/conferenceRoom_1', 'Area_1/conferenceRoom_2']
    """

    def __init__(
        self,
        root: str | os.PathLike,
        areas: Iterable[int | str] | None = None,
        split: str | None = None,
        *,
        class_map: Mapping[str, str | None] = S3DIS_CLASS_MAP,
        scene_map: Mapping[str, str | None] = S3DIS_SCENE_MAP,
        taxonomy: Taxonomy = DEFAULT_TAXONOMY,
        cache_dir: str | os.PathLike | None = None,
    ) -> None:
        self.root = Path(root)
        self.class_map = class_map
        self.scene_map = scene_map
        self.taxonomy = taxonomy
        self.cache_dir = cache_dir
        if not self.root.is_dir():
            raise InputError(f"S3DIS root {self.root} is not a folder")
        found = sorted((f"{p.parent.parent.name}/{p.parent.name}"
                        for p in self.root.glob("Area_*/*/Annotations") if p.is_dir()),
                       key=_natural_key)
        if not found:
            raise InputError(f"no rooms under {self.root}; expected "
                             "Area_N/<roomtype>_<k>/Annotations/<class>_<k>.txt")
        rooms = found
        if areas is not None:
            rooms = _filter_areas(rooms, areas)
        if split is not None:
            in_split = set(split_rooms(self.root, found, split))
            rooms = [r for r in rooms if r in in_split]
        self.rooms: list[str] = rooms
        log.debug("S3DISDataset(%s): %d rooms", self.root, len(rooms))

    def __len__(self) -> int:
        return len(self.rooms)

    def __getitem__(self, index: int | str) -> LabeledCloud:  # type: ignore[override]
        """Room ``index`` (position, negative allowed) or room id ``"Area_N/<room>"``."""
        if isinstance(index, str):
            if index not in self.rooms:
                raise InputError(f"room {index!r} is not in this dataset ({len(self)} rooms)")
            room = index
        else:
            room = self.rooms[index]
        return read_s3dis_room(self.root / room, self.class_map, self.scene_map,
                               self.taxonomy, self.cache_dir)

    def __repr__(self) -> str:
        return f"S3DISDataset({str(self.root)!r}, {len(self)} rooms)"


# --- private helpers (inputs already validated by the public functions) ---------------


def _natural_key(text: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


def _room_type(room: str) -> str:
    match = _NAME_RE.match(room)
    return match["kind"] if match else room


def _filter_areas(rooms: list[str], areas: Iterable[int | str]) -> list[str]:
    wanted = {a if isinstance(a, str) else f"Area_{int(a)}" for a in areas}
    present = {r.split("/")[0] for r in rooms}
    unknown = wanted - present
    if unknown:
        raise InputError(f"areas {sorted(unknown)} not found; available: "
                         f"{', '.join(sorted(present, key=_natural_key))}")
    return [r for r in rooms if r.split("/")[0] in wanted]


def _annotation_files(room_dir: Path) -> list[Path]:
    ann_dir = room_dir / "Annotations"
    if not ann_dir.is_dir():
        raise InputError(f"{room_dir} has no Annotations folder; expected "
                         "<room>/Annotations/<class>_<k>.txt")
    files = []
    for path in ann_dir.glob("*.txt"):
        if _NAME_RE.match(path.stem):
            files.append(path)
        else:
            log.warning("skipping %s: not named <class>_<k>.txt (a duplicate?)", path)
    if not files:
        raise InputError(f"{ann_dir} holds no <class>_<k>.txt annotation files")
    return sorted(files, key=lambda p: _natural_key(p.stem))


def _parsed_room(room_dir: Path, files: list[Path],
                 cache_dir: str | os.PathLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """xyz (N,3) float32, rgb (N,3) uint8, file index (N,) int64 -- from cache if fresh."""
    cache = None
    if cache_dir is not None:
        cache = _cache_path(Path(cache_dir), room_dir, files)
        if cache.is_file():
            try:
                with np.load(cache) as data:
                    log.debug("cache hit %s", cache)
                    return data["xyz"], data["rgb"], data["file_index"].astype(np.int64)
            except (OSError, ValueError, KeyError) as exc:
                log.warning("ignoring unreadable cache %s (%s); re-parsing", cache, exc)
    tables = [_parse_annotation(p) for p in files]
    rows = np.concatenate(tables)
    if len(rows) == 0:
        raise InputError(f"{room_dir}: the annotation files hold no points")
    xyz = rows[:, :3].astype(np.float32)
    rgb = np.clip(rows[:, 3:], 0, 255).astype(np.uint8)
    file_index = np.repeat(np.arange(len(files)), [len(t) for t in tables])
    if cache is not None:
        for old in cache.parent.glob(cache.name.rsplit("_", 1)[0] + "_*.npz"):
            old.unlink()  # an earlier state of this room
        write_atomic(cache, lambda p: np.savez(p, xyz=xyz, rgb=rgb,
                                               file_index=file_index.astype(np.int32)))
        log.debug("cached %s", cache)
    return xyz, rgb, file_index


def _cache_path(cache_dir: Path, room_dir: Path, files: list[Path]) -> Path:
    where = str(room_dir.resolve())
    state = [_CACHE_VERSION] + [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in files]
    room_hash = hashlib.sha1(where.encode()).hexdigest()[:12]
    state_hash = hashlib.sha1(json.dumps(state).encode()).hexdigest()[:12]
    return cache_dir / f"{room_dir.name}_{room_hash}_{state_hash}.npz"


def _parse_annotation(path: Path) -> np.ndarray:
    """Rows (m, 6) float64 of one annotation file, junk repaired or dropped."""
    raw = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    control = (raw < 32) & (raw != 9) & (raw != 10) & (raw != 13) | (raw == 127)
    if control.any():
        log.warning("%s: %d stray control bytes (NUL -> space, others deleted)",
                    path, int(control.sum()))
        raw = np.where(raw == 0, np.uint8(32), raw)[~control | (raw == 0)]
    if not (raw > 32).any():
        log.warning("%s is empty", path)
        return np.empty((0, _COLUMNS))
    table = pd.read_csv(io.BytesIO(raw.tobytes()), sep=r"\s+", header=None,
                        names=range(_COLUMNS), on_bad_lines="skip", engine="c")
    if not all(pd.api.types.is_numeric_dtype(dtype) for dtype in table.dtypes):
        table = table.apply(pd.to_numeric, errors="coerce")
    rows = table.to_numpy(dtype=np.float64, na_value=np.nan)
    good = np.isfinite(rows).all(axis=1)
    dropped = _count_lines(raw) - int(good.sum())
    if dropped:
        log.warning("%s: dropped %d malformed lines (not six numbers)", path, dropped)
    return rows[good]


def _count_lines(raw: np.ndarray) -> int:
    """Number of lines with any non-whitespace byte."""
    ink = np.concatenate([[0], np.cumsum(raw > 32)])
    ends = np.concatenate([np.flatnonzero(raw == 10), [len(raw)]])
    starts = np.concatenate([[0], ends[:-1] + 1])
    return int((ink[ends] - ink[np.minimum(starts, len(raw))] > 0).sum())
