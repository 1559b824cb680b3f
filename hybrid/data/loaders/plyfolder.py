"""A folder of labeled PLY files (``label``/``instance`` vertex properties), one room each.

An optional ``scenes.json`` in the folder, ``{"<file stem>": "<scene name>"}``, gives
each room's scene type (a name of the taxonomy's scenes); files it does not list get
scene -1. This is the layout :func:`hybrid.data.io.write_cloud` produces.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import read_cloud
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.errors import InputError

log = logging.getLogger(__name__)


class PlyFolderDataset(Sequence[LabeledCloud]):
    """The ``*.ply`` files of a folder, read lazily in name order.

    Parameters
    ----------
    root : path
        The folder.
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY
        The label space of the files' ``label`` values and of ``scenes.json``.

    Attributes
    ----------
    rooms : list of str
        File stems, sorted.
    scenes : dict of str to int
        Stem -> scene index, from ``scenes.json`` (empty without it).

    Raises
    ------
    InputError
        If ``root`` is not a folder, holds no ``.ply`` file, or ``scenes.json`` is not a
        JSON object of known scene names.

    Examples
    --------
    >>> ds = PlyFolderDataset("out/labeled")  # doctest: +SKIP
    >>> ds.rooms, ds[0].scene_name            # doctest: +SKIP
    (['office_1', 'parlor_2'], 'office')
    """

    def __init__(self, root: str | os.PathLike, taxonomy: Taxonomy = DEFAULT_TAXONOMY) -> None:
        self.root = Path(root)
        self.taxonomy = taxonomy
        if not self.root.is_dir():
            raise InputError(f"PLY folder {self.root} is not a folder")
        self._paths = sorted(p for p in self.root.iterdir()
                             if p.suffix.lower() == ".ply" and p.is_file())
        if not self._paths:
            raise InputError(f"no .ply files in {self.root}")
        self.rooms: list[str] = [p.stem for p in self._paths]
        self.scenes: dict[str, int] = self._read_scenes()

    def _read_scenes(self) -> dict[str, int]:
        path = self.root / "scenes.json"
        if not path.is_file():
            return {}
        try:
            names = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path} is not valid JSON: {exc}") from None
        if not isinstance(names, dict):
            raise InputError(f'{path} must be an object {{"<file stem>": "<scene>"}}, got '
                             f"{type(names).__name__}")
        try:
            scenes = {str(stem): self.taxonomy.scene_index(name) for stem, name in names.items()}
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None
        stray = sorted(set(scenes) - set(self.rooms))
        if stray:
            log.warning("%s names rooms with no .ply file: %s", path, ", ".join(stray[:5]))
        return scenes

    def __len__(self) -> int:
        return len(self._paths)

    def __getitem__(self, index: int) -> LabeledCloud:  # type: ignore[override]
        path = self._paths[index]
        cloud = read_cloud(path, self.taxonomy)
        return replace(cloud, scene=self.scenes.get(path.stem, cloud.scene))

    def __repr__(self) -> str:
        return f"PlyFolderDataset({str(self.root)!r}, {len(self)} rooms)"
