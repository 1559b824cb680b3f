"""Matterport3D regions: ``<house>/region_segmentations/region<N>.ply`` + the ``.house`` file.

Formats (Matterport3D ``data_organization.md``):

* ``region<N>.ply``: a triangle mesh; vertices ``x y z nx ny nz tx ty red green blue``,
  faces ``vertex_indices`` (3 ints), ``material_id``, ``segment_id`` (object instance)
  and ``category_id`` (the *category_mapping.tsv index* of the object's raw category;
  -1 or 0 when unlabeled).
* ``<house>/house_segmentations/<house>.house``: ascii lines; the two used here are

  - ``C category_index category_mapping_index category_mapping_name mpcat40_index
    mpcat40_name 0 0 0 0 0``: a face's ``category_id`` equals a C line's
    ``category_mapping_index``, which gives its mpcat40 name. Raw names may contain
    spaces, so the line is parsed from both ends.
  - ``R region_index level_index 0 0 label px py pz xlo ylo zlo xhi yhi zhi 0 0 0 0 0``:
    ``label`` is the region's one-letter code (``b`` bedroom, ``o`` office, ...).

Each vertex takes the class voted by the faces around it (ties go to the lower class
index) and the smallest object id among the faces of that class; vertices of no
labeled face get -1. mpcat40 names go through ``MPCAT40_CLASS_MAP`` and region codes
through ``MATTERPORT_REGION_MAP``; names missing from a map are logged, never dropped.
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyParseError

from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import ply_vertex_fields
from hybrid.data.taxonomy import (
    DEFAULT_TAXONOMY,
    MATTERPORT_REGION_MAP,
    MPCAT40_CLASS_MAP,
    Taxonomy,
    map_names,
)
from hybrid.errors import InputError

log = logging.getLogger(__name__)

_REGION_RE = re.compile(r"^region(\d+)$")


@dataclass(frozen=True)
class HouseInfo:
    """What the loader needs from a ``.house`` file.

    Attributes
    ----------
    categories : dict of int to str
        ``category_mapping_index`` (= a face's ``category_id``) -> mpcat40 name.
    regions : dict of int to str
        Region index -> region label code (``"b"``, ``"o"``, ...).
    """

    categories: dict[int, str]
    regions: dict[int, str]


def read_house_file(path: str | os.PathLike) -> HouseInfo:
    """Parse the ``C`` and ``R`` lines of a Matterport3D ``.house`` file.

    Raises
    ------
    InputError
        If the file is missing, or a C or R line is too short to parse.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such .house file: {path}")
    categories: dict[int, str] = {}
    regions: dict[int, str] = {}
    with open(path, encoding="utf-8", errors="replace") as stream:  # one line per record
        for number, line in enumerate(stream, 1):
            tokens = line.split()
            kind = tokens[0] if tokens else ""
            try:
                if kind == "C":
                    # C idx mapping_idx <raw name, maybe with spaces> mpcat40_idx mpcat40_name 0*5
                    if len(tokens) < 11 or not tokens[-7].lstrip("-").isdigit():
                        raise ValueError
                    categories[int(tokens[2])] = tokens[-6]
                elif kind == "R":
                    regions[int(tokens[1])] = tokens[5]
            except (IndexError, ValueError):
                raise InputError(f"{path}:{number}: malformed {kind} line "
                                 f"{line.strip()[:80]!r}") from None
    log.debug("%s: %d categories, %d regions", path, len(categories), len(regions))
    return HouseInfo(categories, regions)


def read_matterport_region(
    ply_path: str | os.PathLike,
    house: HouseInfo | str | os.PathLike | None = None,
    class_map: Mapping[str, str | None] = MPCAT40_CLASS_MAP,
    region_map: Mapping[str, str | None] = MATTERPORT_REGION_MAP,
    taxonomy: Taxonomy = DEFAULT_TAXONOMY,
) -> LabeledCloud:
    """Read one region mesh as a labeled cloud of its vertices.

    Parameters
    ----------
    ply_path : path
        ``.../<house>/region_segmentations/region<N>.ply``.
    house : HouseInfo or path, optional
        The parsed ``.house`` file or its path; None looks for the single ``*.house``
        in ``<house>/house_segmentations/``.
    class_map : mapping, default=MPCAT40_CLASS_MAP
        mpcat40 name -> taxonomy class (None = unlabeled).
    region_map : mapping, default=MATTERPORT_REGION_MAP
        Region code -> taxonomy scene (None = unknown scene).
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY

    Returns
    -------
    LabeledCloud
        One point per vertex; ``labels`` by face vote, ``instances`` from the faces'
        ``segment_id``, ``scene`` from the region's code, ``name`` = ``"<house>/region<N>"``.

    Raises
    ------
    InputError
        Missing/corrupt PLY, no face element or no ``category_id``/``vertex_indices``,
        non-triangle faces, face indices out of range, or no ``.house`` file found.
    """
    ply_path = Path(ply_path)
    if not ply_path.is_file():
        raise InputError(f"no such region file: {ply_path}")
    match = _REGION_RE.match(ply_path.stem)
    if match is None:
        raise InputError(f"{ply_path}: region files are named region<N>.ply")
    house = _house_info(ply_path, house)
    fields, faces, category, segment = _read_region_mesh(ply_path)

    ids = np.unique(category)
    known = np.array([i for i in ids if int(i) in house.categories], dtype=np.int64)
    unknown = sorted(int(i) for i in ids if int(i) not in house.categories and i > 0)
    if unknown:
        log.warning("%s: face category ids %s are not in the .house C lines (unlabeled)",
                    ply_path, unknown[:10])
    names = [house.categories[int(i)] for i in known]
    mapped, unmapped = map_names(names, class_map, taxonomy.classes)
    if unmapped:
        log.warning("%s: mpcat40 names not in the class map (unlabeled): %s; add them to "
                    "class_map", ply_path, ", ".join(sorted(unmapped)))
    face_labels = np.full(len(category), -1, dtype=np.int64)
    where = np.searchsorted(known, category)
    hit = (where < len(known)) & (known[np.minimum(where, len(known) - 1)] == category)
    face_labels[hit] = mapped[where[hit]]
    labels, instances = _vote(faces, face_labels, segment, len(fields["xyz"]),
                              taxonomy.n_classes)

    region = int(match.group(1))
    code = house.regions.get(region)
    if code is None:
        log.warning("%s: region %d has no R line in the .house file (scene -1)", ply_path, region)
        scene = -1
    else:
        (scene,), unmapped_scene = map_names([code], region_map, taxonomy.scenes)
        if unmapped_scene:
            log.warning("%s: region code %r is not in the region map (scene -1)", ply_path, code)
    house_name = ply_path.parent.parent.name
    return LabeledCloud(
        xyz=fields["xyz"], rgb=fields.get("rgb"), normals=fields.get("normals"),
        labels=labels, instances=instances, scene=int(scene),
        name=f"{house_name}/{ply_path.stem}", taxonomy=taxonomy,
    )


class MatterportDataset(Sequence[LabeledCloud]):
    """The regions of a Matterport3D ``scans`` tree, read lazily.

    Parameters
    ----------
    root : path
        Folder holding ``<house>/region_segmentations/region<N>.ply`` and
        ``<house>/house_segmentations/<house>.house``.
    houses : iterable of str, optional
        House ids to keep; None keeps all.
    class_map, region_map, taxonomy
        Passed to :func:`read_matterport_region`.

    Attributes
    ----------
    rooms : list of str
        Region ids ``"<house>/region<N>"`` in house then region order.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        houses: Iterable[str] | None = None,
        *,
        class_map: Mapping[str, str | None] = MPCAT40_CLASS_MAP,
        region_map: Mapping[str, str | None] = MATTERPORT_REGION_MAP,
        taxonomy: Taxonomy = DEFAULT_TAXONOMY,
    ) -> None:
        self.root = Path(root)
        self.class_map = class_map
        self.region_map = region_map
        self.taxonomy = taxonomy
        if not self.root.is_dir():
            raise InputError(f"Matterport3D root {self.root} is not a folder")
        paths = [p for p in self.root.glob("*/region_segmentations/region*.ply")
                 if _REGION_RE.match(p.stem)]
        paths.sort(key=lambda p: (p.parent.parent.name, int(_REGION_RE.match(p.stem)[1])))
        if houses is not None:
            wanted = set(houses)
            found = {p.parent.parent.name for p in paths}
            if wanted - found:
                raise InputError(f"houses {sorted(wanted - found)} not under {self.root}; "
                                 f"available: {', '.join(sorted(found)) or 'none'}")
            paths = [p for p in paths if p.parent.parent.name in wanted]
        if not paths:
            raise InputError(f"no region PLY files under {self.root}; expected "
                             "<house>/region_segmentations/region<N>.ply")
        self._paths = paths
        self._houses: dict[str, HouseInfo] = {}
        self.rooms: list[str] = [f"{p.parent.parent.name}/{p.stem}" for p in paths]

    def __len__(self) -> int:
        return len(self._paths)

    def __getitem__(self, index: int) -> LabeledCloud:  # type: ignore[override]
        path = self._paths[index]
        house = path.parent.parent.name
        if house not in self._houses:  # parse each .house file once
            self._houses[house] = _house_info(path, None)
        return read_matterport_region(path, self._houses[house], self.class_map,
                                      self.region_map, self.taxonomy)

    def __repr__(self) -> str:
        return f"MatterportDataset({str(self.root)!r}, {len(self)} regions)"


# --- private helpers (inputs already validated by the public functions) ---------------


def _house_info(ply_path: Path, house: HouseInfo | str | os.PathLike | None) -> HouseInfo:
    if isinstance(house, HouseInfo):
        return house
    if house is not None:
        return read_house_file(house)
    folder = ply_path.parent.parent / "house_segmentations"
    found = sorted(folder.glob("*.house"))
    if len(found) != 1:
        raise InputError(f"{ply_path}: expected one .house file in {folder}, found "
                         f"{len(found)}; pass house=... explicitly")
    return read_house_file(found[0])


def _read_region_mesh(path: Path) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray]:
    """Vertex fields, faces (F, 3) int64, face category (F,) and segment (F,) ids."""
    try:
        ply = PlyData.read(str(path), mmap="c",
                           known_list_len={"face": {"vertex_indices": 3}})
        fields = ply_vertex_fields(ply, path)
        if "face" not in ply:
            raise InputError(f"{path} has no 'face' element; a region file is a mesh")
        face = ply["face"].data
        missing = [k for k in ("vertex_indices", "category_id") if k not in face.dtype.names]
        if missing:
            raise InputError(f"{path}: face element lacks {', '.join(missing)}")
        faces = np.asarray(face["vertex_indices"].tolist() if face.dtype["vertex_indices"].kind
                           == "O" else face["vertex_indices"], dtype=np.int64)
    except InputError:
        raise
    except (PlyParseError, ValueError, OSError, EOFError) as exc:
        raise InputError(f"cannot read {path}: corrupt or non-triangle region mesh "
                         f"({' '.join(str(exc).split())})") from None
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(f"{path}: faces must be triangles, got shape {faces.shape}")
    n = len(fields["xyz"])
    if faces.size and (faces.min() < 0 or faces.max() >= n):
        raise InputError(f"{path}: face vertex indices span [{faces.min()}, {faces.max()}] "
                         f"but there are {n} vertices")
    category = np.asarray(face["category_id"], dtype=np.int64)
    segment = (np.asarray(face["segment_id"], dtype=np.int64) if "segment_id" in face.dtype.names
               else np.full(len(faces), -1, dtype=np.int64))
    return fields, faces, category, segment


def _vote(faces: np.ndarray, face_labels: np.ndarray, face_segments: np.ndarray,
          n: int, n_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex majority class over incident labeled faces, and that class's min object."""
    labeled = face_labels >= 0
    vertex = faces[labeled].ravel()
    label = np.repeat(face_labels[labeled], 3)
    segment = np.repeat(face_segments[labeled], 3)
    votes = np.bincount(vertex * n_classes + label, minlength=n * n_classes)
    votes = votes.reshape(n, n_classes)
    labels = np.where(votes.any(axis=1), votes.argmax(axis=1), -1)
    winner = label == labels[vertex]
    order = np.lexsort((segment[winner], vertex[winner]))  # by vertex, then object id
    v, s = vertex[winner][order], segment[winner][order]
    first = np.ones(len(v), dtype=bool)
    first[1:] = v[1:] != v[:-1]
    instances = np.full(n, -1, dtype=np.int64)
    instances[v[first]] = s[first]
    return labels, instances
