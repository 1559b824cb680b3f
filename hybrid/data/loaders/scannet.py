"""ScanNet v2 scenes: ``[scans/]<scene>/`` with the files of the public release.

Files of a scene folder ``<scene>`` (e.g. ``scene0000_00``):

* ``<scene>_vh_clean_2.ply``: the cleaned, decimated mesh; its vertices (``x y z red
  green blue alpha``, metres, z up) are the points.
* ``<scene>_vh_clean_2.0.010000.segs.json``: ``{"segIndices": [...]}``, the mesh
  over-segment of every vertex.
* ``<scene>.aggregation.json``: ``{"segGroups": [{"objectId": k, "label": raw
  category, "segments": [over-segment ids]}, ...]}``, the annotated objects.
* ``<scene>.txt``: ``key = value`` lines; ``sceneType`` gives the room type and
  ``axisAlignment`` (16 numbers, a row-major 4x4 matrix) turns the scan to the axes.

A vertex takes the object whose over-segments contain its own (a later object wins
where two list the same over-segment, as in ScanNet's own export script): ``instances``
is the object's ``objectId``, ``labels`` its raw category mapped onto the taxonomy,
either through NYU40 (``scannetv2-labels.combined.tsv``'s ``raw_category`` ->
``nyu40class`` columns, then :data:`~hybrid.data.taxonomy.NYU40_CLASS_MAP`) or, without
that file, through the built-in :data:`~hybrid.data.taxonomy.SCANNET_RAW_CLASS_MAP`.
Vertices of no object are unlabelled (-1). The scene type goes through
:data:`~hybrid.data.taxonomy.SCANNET_SCENE_MAP`; types with no counterpart among the
six scenes get scene -1, which the training loss ignores. Names missing from a map are
logged and unlabelled, never dropped silently.

Parsed scenes can be cached as ``.npz`` (``cache_dir``), keyed by the scene folder and
the size and mtime of its four files; the maps and the axis alignment are applied on
every read, so editing a map never needs a cache flush.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyParseError

from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import ply_vertex_fields
from hybrid.data.loaders.splits import split_rooms
from hybrid.data.taxonomy import (
    DEFAULT_TAXONOMY,
    NYU40_CLASS_MAP,
    SCANNET_RAW_CLASS_MAP,
    SCANNET_SCENE_MAP,
    Taxonomy,
    map_names,
)
from hybrid.errors import InputError
from hybrid.fileio import write_atomic

log = logging.getLogger(__name__)

#: ScanNet's label table, looked up in the data set folder by :class:`ScanNetDataset`.
LABEL_MAP_FILE = "scannetv2-labels.combined.tsv"
#: ScanNet's official per-split scene lists (``scannetv2_train.txt``, ...).
SPLIT_LIST_FILE = "scannetv2_{split}.txt"
_CACHE_VERSION = 1


@dataclass(frozen=True)
class ScanNetFiles:
    """The files of one scene folder (see the module docstring)."""

    mesh: Path
    segments: Path
    aggregation: Path
    info: Path

    @classmethod
    def of(cls, scene_dir: str | os.PathLike) -> ScanNetFiles:
        """The file names ScanNet gives the scene in ``scene_dir`` (named after it)."""
        scene_dir = Path(scene_dir)
        name = scene_dir.name
        return cls(mesh=scene_dir / f"{name}_vh_clean_2.ply",
                   segments=scene_dir / f"{name}_vh_clean_2.0.010000.segs.json",
                   aggregation=scene_dir / f"{name}.aggregation.json",
                   info=scene_dir / f"{name}.txt")


def read_label_map(path: str | os.PathLike) -> dict[str, str]:
    """Raw category -> NYU40 class name, from ``scannetv2-labels.combined.tsv``.

    Raises
    ------
    InputError
        Missing file, or no ``raw_category`` / ``nyu40class`` column in its header.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such ScanNet label map: {path}")
    with open(path, encoding="utf-8", errors="replace", newline="") as stream:
        rows = csv.DictReader(stream, delimiter="\t")
        missing = {"raw_category", "nyu40class"} - set(rows.fieldnames or ())
        if missing:
            raise InputError(f"{path}: the header lacks {', '.join(sorted(missing))}; "
                             f"expected ScanNet's {LABEL_MAP_FILE}")
        return {row["raw_category"]: row["nyu40class"] for row in rows
                if row.get("raw_category") and row.get("nyu40class")}


def read_scannet_scene(
    scene_dir: str | os.PathLike,
    label_map: Mapping[str, str] | str | os.PathLike | None = None,
    *,
    raw_class_map: Mapping[str, str | None] = SCANNET_RAW_CLASS_MAP,
    nyu40_map: Mapping[str, str | None] = NYU40_CLASS_MAP,
    scene_map: Mapping[str, str | None] = SCANNET_SCENE_MAP,
    taxonomy: Taxonomy = DEFAULT_TAXONOMY,
    align: bool = True,
    cache_dir: str | os.PathLike | None = None,
) -> LabeledCloud:
    """Read one ScanNet scene as a labeled cloud of its mesh vertices.

    Parameters
    ----------
    scene_dir : path
        ``.../scans/<scene>``, holding the files listed in the module docstring.
    label_map : mapping or path, optional
        Raw category -> NYU40 class (e.g. :func:`read_label_map` of
        ``scannetv2-labels.combined.tsv``, or its path); None maps raw categories with
        ``raw_class_map`` instead.
    raw_class_map : mapping, default=SCANNET_RAW_CLASS_MAP
        Raw category -> taxonomy class (None = unlabelled), used without ``label_map``.
    nyu40_map : mapping, default=NYU40_CLASS_MAP
        NYU40 class -> taxonomy class, used with ``label_map``.
    scene_map : mapping, default=SCANNET_SCENE_MAP
        ``sceneType`` -> taxonomy scene (None = no scene label, -1).
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY
    align : bool, default=True
        Apply the ``axisAlignment`` matrix of ``<scene>.txt`` (when it has one), so the
        room's walls run along x and y as the room-frame features expect.
    cache_dir : path, optional
        Folder for parsed-scene ``.npz`` caches; None parses the files every time.

    Returns
    -------
    LabeledCloud
        One point per vertex, with ``rgb``, ``labels``, ``instances`` (objectId, -1 for
        no object), ``scene`` and ``name`` = ``"<scene>"``.

    Raises
    ------
    InputError
        A missing mesh, over-segment or aggregation file; a corrupt PLY or JSON; an
        over-segment list whose length differs from the vertex count; a malformed
        ``segGroups`` entry or ``axisAlignment`` line.

    Examples
    --------
    >>> cloud = read_scannet_scene("scannet/scans/scene0000_00")  # doctest: +SKIP
    >>> cloud.scene_name, cloud.instances.max()                   # doctest: +SKIP
    (None, 51)
    """
    scene_dir = Path(scene_dir)
    files = ScanNetFiles.of(scene_dir)
    parsed = _parsed_scene(scene_dir, files, cache_dir)
    raw = [str(name) for name in parsed["group_labels"]]
    if label_map is None:
        group_labels, unmapped = map_names(raw, raw_class_map, taxonomy.classes)
        if unmapped:
            log.warning("%s: raw categories not in the class map (unlabelled): %s; add them to "
                        "raw_class_map or give %s", scene_dir, ", ".join(sorted(unmapped)),
                        LABEL_MAP_FILE)
    else:
        nyu = read_label_map(label_map) if isinstance(label_map, str | os.PathLike) else label_map
        unknown = sorted({r for r in raw if r not in nyu})
        if unknown:
            log.warning("%s: raw categories not in the label map (unlabelled): %s", scene_dir,
                        ", ".join(unknown))
        group_labels, unmapped = map_names([nyu.get(r, "") for r in raw], nyu40_map,
                                           taxonomy.classes)
        unmapped.discard("")
        if unmapped:
            log.warning("%s: NYU40 classes not in the NYU40 map (unlabelled): %s; add them "
                        "to nyu40_map", scene_dir, ", ".join(sorted(unmapped)))
    group = parsed["vertex_group"].astype(np.int64)
    inside = group >= 0
    labels = np.full(len(group), -1, dtype=np.int64)
    labels[inside] = group_labels[group[inside]]
    instances = np.full(len(group), -1, dtype=np.int64)
    instances[inside] = parsed["group_objects"][group[inside]]

    scene_type = str(parsed["scene_type"])
    scene = -1
    if not scene_type:
        log.warning("%s: no sceneType in %s (scene -1)", scene_dir, files.info.name)
    else:
        (scene,), unmapped_scene = map_names([scene_type], scene_map, taxonomy.scenes)
        if unmapped_scene:
            log.warning("%s: scene type %r is not in the scene map (scene -1); add it to "
                        "scene_map", scene_dir, scene_type)
        elif scene < 0:
            log.info("%s: scene type %r maps to no scene (scene -1)", scene_dir, scene_type)
    xyz = parsed["xyz"]
    if align and parsed["alignment"].size:
        m = parsed["alignment"].astype(np.float64)
        # einsum, not (N, 3) @ (3, 3): BLAS takes 10x longer on that thin product
        xyz = (np.einsum("ij,kj->ik", xyz.astype(np.float64), m[:3, :3]) + m[:3, 3])
        xyz = xyz.astype(np.float32)
    rgb = parsed["rgb"] if len(parsed["rgb"]) else None  # stored empty when the mesh has none
    return LabeledCloud(xyz=xyz, rgb=rgb, labels=labels, instances=instances,
                        scene=int(scene), name=scene_dir.name, taxonomy=taxonomy)


class ScanNetDataset(Sequence[LabeledCloud]):
    """The scenes of a ScanNet tree, read lazily.

    Parameters
    ----------
    root : path
        Folder holding the scene folders, directly or in ``scans/``; also where
        ``scannetv2-labels.combined.tsv``, ``splits.json`` or ``scannetv2_<split>.txt``
        are looked for.
    split : str, optional
        A split of ``root/splits.json`` or, without it, of ``root/scannetv2_<split>.txt``
        (ScanNet's official lists); None keeps all scenes.
    label_map : "auto", None, mapping or path, default="auto"
        ``"auto"``: ``root/scannetv2-labels.combined.tsv`` when it exists, else the
        built-in raw-category map; otherwise passed to :func:`read_scannet_scene`.
    raw_class_map, nyu40_map, scene_map, taxonomy, align, cache_dir
        Passed to :func:`read_scannet_scene`.

    Attributes
    ----------
    rooms : list of str
        Scene ids, sorted.

    Raises
    ------
    InputError
        ``root`` is not a folder or holds no scene, or the split is unusable.

    Examples
    --------
    >>> ds = ScanNetDataset("scannet", split="train", cache_dir="cache")  # doctest: +SKIP
    >>> ds.rooms[:2]                                                     # doctest: +SKIP
    ['scene0000_00', 'scene0000_01']
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str | None = None,
        *,
        label_map: Mapping[str, str] | str | os.PathLike | None = "auto",
        raw_class_map: Mapping[str, str | None] = SCANNET_RAW_CLASS_MAP,
        nyu40_map: Mapping[str, str | None] = NYU40_CLASS_MAP,
        scene_map: Mapping[str, str | None] = SCANNET_SCENE_MAP,
        taxonomy: Taxonomy = DEFAULT_TAXONOMY,
        align: bool = True,
        cache_dir: str | os.PathLike | None = None,
    ) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError(f"ScanNet root {self.root} is not a folder")
        folders = scannet_scene_dirs(self.root)
        if not folders:
            raise InputError(f"no ScanNet scenes under {self.root}; expected "
                             "[scans/]<scene>/<scene>_vh_clean_2.ply")
        self._dirs = {p.name: p for p in folders}
        rooms = sorted(self._dirs)
        if split is not None:
            rooms = split_rooms(self.root, rooms, split, SPLIT_LIST_FILE)
        self.rooms: list[str] = rooms
        if isinstance(label_map, str) and label_map == "auto":
            tsv = self.root / LABEL_MAP_FILE
            label_map = read_label_map(tsv) if tsv.is_file() else None
        elif isinstance(label_map, str | os.PathLike):
            label_map = read_label_map(label_map)  # parsed once, not per scene
        self.label_map = label_map
        self._options = {"raw_class_map": raw_class_map, "nyu40_map": nyu40_map,
                         "scene_map": scene_map, "taxonomy": taxonomy, "align": align,
                         "cache_dir": cache_dir}
        self.taxonomy = taxonomy
        log.debug("ScanNetDataset(%s): %d scenes, %s", self.root, len(rooms),
                  "NYU40 label map" if label_map is not None else "built-in raw map")

    def __len__(self) -> int:
        return len(self.rooms)

    def __getitem__(self, index: int) -> LabeledCloud:  # type: ignore[override]
        return read_scannet_scene(self._dirs[self.rooms[index]], self.label_map,
                                  **self._options)

    def __repr__(self) -> str:
        return f"ScanNetDataset({str(self.root)!r}, {len(self)} scenes)"


def scannet_scene_dirs(root: str | os.PathLike) -> list[Path]:
    """Scene folders under ``root/scans`` or, when it has none, directly under ``root``:
    folders ``<scene>`` that hold ``<scene>_vh_clean_2.ply``."""
    root = Path(root)
    for base in (root / "scans", root):
        found = sorted(p.parent for p in base.glob("*/*_vh_clean_2.ply")
                       if p.name == f"{p.parent.name}_vh_clean_2.ply")
        if found:
            return found
    return []


# --- private helpers (inputs already validated by the public functions) ---------------


def _parsed_scene(scene_dir: Path, files: ScanNetFiles,
                  cache_dir: str | os.PathLike | None) -> dict[str, np.ndarray]:
    """xyz, rgb, vertex_group, group_labels, group_objects, scene_type, alignment."""
    for what, path in (("mesh", files.mesh), ("over-segment", files.segments),
                       ("aggregation", files.aggregation)):
        if not path.is_file():
            raise InputError(f"{scene_dir}: no {what} file {path.name}")
    cache = None
    if cache_dir is not None:
        cache = _cache_path(Path(cache_dir), scene_dir, files)
        if cache.is_file():
            try:
                with np.load(cache) as data:
                    log.debug("cache hit %s", cache)
                    return {key: data[key] for key in data.files}
            except (OSError, ValueError, KeyError) as exc:
                log.warning("ignoring unreadable cache %s (%s); re-parsing", cache, exc)
    xyz, rgb = _read_mesh_vertices(files.mesh)
    segments = _read_segments(files.segments, len(xyz))
    labels, objects, vertex_group = _read_groups(files.aggregation, segments)
    scene_type, alignment = _read_info(files.info)
    parsed = {"xyz": xyz, "rgb": np.empty((0, 3), np.uint8) if rgb is None else rgb,
              "vertex_group": vertex_group.astype(np.int32),
              "group_labels": np.array(labels, dtype=str), "group_objects": objects,
              "scene_type": np.array(scene_type), "alignment": alignment}
    if cache is not None:
        for old in cache.parent.glob(cache.name.rsplit("_", 1)[0] + "_*.npz"):
            old.unlink()  # an earlier state of this scene
        write_atomic(cache, lambda p: np.savez(p, **parsed))
        log.debug("cached %s", cache)
    return parsed


def _cache_path(cache_dir: Path, scene_dir: Path, files: ScanNetFiles) -> Path:
    state: list = [_CACHE_VERSION]
    for path in (files.mesh, files.segments, files.aggregation, files.info):
        stat = path.stat() if path.is_file() else None
        state.append((path.name, stat.st_size if stat else None,
                      stat.st_mtime_ns if stat else None))
    scene_hash = hashlib.sha1(str(scene_dir.resolve()).encode()).hexdigest()[:12]
    state_hash = hashlib.sha1(json.dumps(state).encode()).hexdigest()[:12]
    return cache_dir / f"scannet_{scene_dir.name}_{scene_hash}_{state_hash}.npz"


def _read_mesh_vertices(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        # the faces are not needed; a known list length lets plyfile skip them fast
        ply = PlyData.read(str(path), mmap="c", known_list_len={"face": {"vertex_indices": 3}})
        fields = ply_vertex_fields(ply, path)
    except InputError:
        raise
    except (PlyParseError, ValueError, OSError, EOFError, TypeError) as exc:
        raise InputError(f"cannot read {path}: corrupt or truncated PLY "
                         f"({' '.join(str(exc).split())})") from None
    if len(fields["xyz"]) == 0:
        raise InputError(f"{path} has no vertices")
    return fields["xyz"], fields.get("rgb")


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path} must hold a JSON object, got {type(data).__name__}")
    return data


def _read_segments(path: Path, n_vertices: int) -> np.ndarray:
    data = _read_json(path)
    try:
        segments = np.asarray(data["segIndices"], dtype=np.int64)
    except KeyError:
        raise InputError(f"{path} has no 'segIndices' list") from None
    except (TypeError, ValueError):
        raise InputError(f"{path}: 'segIndices' must be a list of integers") from None
    if segments.shape != (n_vertices,):
        raise InputError(f"{path} gives {segments.size} over-segment ids for a mesh of "
                         f"{n_vertices} vertices; the files belong to different scenes")
    return segments


def _read_groups(path: Path, segments: np.ndarray) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Raw label and objectId per group, and the group of every vertex (-1 = none)."""
    groups = _read_json(path).get("segGroups")
    if not isinstance(groups, list):
        raise InputError(f"{path} has no 'segGroups' list")
    labels, objects, members = [], [], []
    for k, group in enumerate(groups):  # one entry per object, not per point
        try:
            labels.append(str(group["label"]))
            objects.append(int(group.get("objectId", group.get("id", k))))
            members.append(np.asarray(group["segments"], dtype=np.int64).ravel())
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{path}: segGroups[{k}] needs 'label' and a list of integer "
                             "'segments'") from None
    vertex_group = np.full(len(segments), -1, dtype=np.int64)
    if members:
        segs = np.concatenate(members)
        owner = np.repeat(np.arange(len(members)), [len(m) for m in members])
        # a later group wins an over-segment listed twice: keep its last occurrence
        ids, last = np.unique(segs[::-1], return_index=True)
        owner_of = owner[::-1][last]
        where = np.clip(np.searchsorted(ids, segments), 0, max(len(ids) - 1, 0))
        hit = ids[where] == segments if len(ids) else np.zeros(len(segments), bool)
        vertex_group[hit] = owner_of[where[hit]]
        if len(ids) < len(segs):
            log.debug("%s: %d over-segments listed by more than one object", path,
                      len(segs) - len(ids))
    return labels, np.asarray(objects, dtype=np.int64), vertex_group


_INFO_RE = re.compile(r"^\s*(\w+)\s*=\s*(.*?)\s*$")


def _read_info(path: Path) -> tuple[str, np.ndarray]:
    """``sceneType`` ("" when absent) and ``axisAlignment`` (4, 4) (empty when absent)."""
    if not path.is_file():
        log.warning("no %s: no scene type, no axis alignment", path)
        return "", np.empty((0, 0))
    values = {}
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        match = _INFO_RE.match(line)
        if match:
            values[match[1]] = match[2]
    alignment = np.empty((0, 0))
    if "axisAlignment" in values:
        try:
            alignment = np.array(values["axisAlignment"].split(), dtype=np.float64)
        except ValueError:
            alignment = np.empty(0)
        if alignment.shape != (16,) or not np.isfinite(alignment).all():
            raise InputError(f"{path}: axisAlignment must be 16 numbers (a 4x4 matrix), got "
                             f"{values['axisAlignment'][:60]!r}")
        alignment = alignment.reshape(4, 4)
    return values.get("sceneType", ""), alignment
