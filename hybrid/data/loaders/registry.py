"""Open a labelled data set folder whatever its layout: S3DIS, ScanNet, Matterport3D or a
folder of labelled PLY files, by name or detected from the files it holds.

This is what `hybrid train --data`, `hybrid evaluate --data` and
:func:`hybrid.engine.dataset.load_split` read through.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from hybrid.data.cloud import LabeledCloud
from hybrid.data.loaders.matterport import MatterportDataset
from hybrid.data.loaders.plyfolder import PlyFolderDataset
from hybrid.data.loaders.s3dis import S3DISDataset
from hybrid.data.loaders.scannet import ScanNetDataset, scannet_scene_dirs
from hybrid.data.loaders.splits import split_rooms
from hybrid.errors import InputError

#: Dataset layouts, in the order :func:`detect_format` tries them.
DATASET_FORMATS: tuple[str, ...] = ("s3dis", "scannet", "matterport", "plyfolder")
_LAYOUTS = {
    "s3dis": "Area_N/<room>/Annotations/<class>_<k>.txt",
    "scannet": "[scans/]<scene>/<scene>_vh_clean_2.ply (+ .aggregation.json, segs.json, .txt)",
    "matterport": "<house>/region_segmentations/region<N>.ply + the .house file",
    "plyfolder": "*.ply files with label (and instance) vertex properties",
}


def detect_format(root: str | os.PathLike) -> str:
    """The layout of a data set folder, one of :data:`DATASET_FORMATS`.

    Raises
    ------
    InputError
        ``root`` is not a folder, or none of the layouts matches.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"data folder {root} is not a folder")
    if any(p.is_dir() for p in root.glob("Area_*/*/Annotations")):
        return "s3dis"
    if scannet_scene_dirs(root):
        return "scannet"
    if any(root.glob("*/region_segmentations/region*.ply")):
        return "matterport"
    if any(p.suffix.lower() == ".ply" for p in root.iterdir()):
        return "plyfolder"
    layouts = "; ".join(f"{name}: {layout}" for name, layout in _LAYOUTS.items())
    raise InputError(f"no rooms under {root}: it holds no data set layout this toolkit reads "
                     f"({layouts})")


def open_dataset(root: str | os.PathLike, split: str | None = None, *,
                 data_format: str = "auto",
                 cache_dir: str | os.PathLike | None = None) -> Sequence[LabeledCloud]:
    """The rooms of a data set folder (read lazily), with their default maps.

    Parameters
    ----------
    root : path
    split : str, optional
        A split of ``root/splits.json`` (ScanNet: also ``scannetv2_<split>.txt``);
        None keeps every room.
    data_format : {"auto", "s3dis", "scannet", "matterport", "plyfolder"}, default="auto"
        "auto" detects it (:func:`detect_format`).
    cache_dir : path, optional
        Parsed-room cache of the S3DIS and ScanNet loaders (the others read binary
        files fast and do not cache).

    Returns
    -------
    sequence of LabeledCloud
        With a ``rooms`` attribute (room ids).

    Raises
    ------
    InputError
        An unknown format, a folder of no known layout, or an unusable split.
    """
    if cache_dir is not None and str(cache_dir) != "":
        from hybrid.fileio import check_output_dir

        # refused before any room is parsed (writing the first would fail)
        check_output_dir(cache_dir, "cache folder", "--cache-dir")
    if data_format == "auto":
        data_format = detect_format(root)
    if data_format not in _OPENERS:
        raise InputError(f"unknown data format {data_format!r}; choose auto or one of "
                         f"{', '.join(DATASET_FORMATS)}")
    return _OPENERS[data_format](Path(root), split, cache_dir)


class RoomSubset(Sequence[LabeledCloud]):
    """The rooms ``rooms`` of a lazily read data set, in that order."""

    def __init__(self, data: Sequence[LabeledCloud], rooms: list[str]) -> None:
        position = {room: i for i, room in enumerate(data.rooms)}
        self.data, self.rooms = data, list(rooms)
        self._index = [position[r] for r in self.rooms]

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, index: int) -> LabeledCloud:  # type: ignore[override]
        return self.data[self._index[index]]

    def __repr__(self) -> str:
        return f"RoomSubset({self.data!r}, {len(self)} rooms)"


def _split(data, root: Path, split: str | None) -> Sequence[LabeledCloud]:
    # Matterport3D and PLY folders have no split files of their own: splits.json
    return data if split is None else RoomSubset(data, split_rooms(root, data.rooms, split))


_OPENERS: dict[str, Callable[[Path, str | None, object], Sequence[LabeledCloud]]] = {
    "s3dis": lambda root, split, cache: S3DISDataset(root, split=split, cache_dir=cache),
    "scannet": lambda root, split, cache: ScanNetDataset(root, split=split, cache_dir=cache),
    "matterport": lambda root, split, cache: _split(MatterportDataset(root), root, split),
    "plyfolder": lambda root, split, cache: _split(PlyFolderDataset(root), root, split),
}
