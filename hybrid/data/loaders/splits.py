"""Named splits of a data set's rooms, shared by the loaders.

A split is read from ``<root>/splits.json`` (``{"train": [room ids], "val": [...],
"test": [...]}``) or, for loaders that name one, from a per-split list file of the
data set's own layout (ScanNet's ``scannetv2_<split>.txt``, one scene id per line).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from hybrid.errors import InputError

SPLITS_FILE = "splits.json"


def split_rooms(root: str | os.PathLike, rooms: list[str], split: str,
                list_file: str | None = None) -> list[str]:
    """The rooms of ``split``, in the order of ``rooms``.

    Parameters
    ----------
    root : path
        The data set folder holding ``splits.json`` (or the list file).
    rooms : list of str
        Every room id found under ``root``.
    split : str
        Split name.
    list_file : str, optional
        A per-split list, e.g. ``"scannetv2_{split}.txt"``, read when ``splits.json``
        does not exist.

    Returns
    -------
    list of str

    Raises
    ------
    InputError
        Neither file exists, ``splits.json`` is not a JSON object or lacks ``split``, or
        the split names rooms that are not under ``root``.
    """
    root = Path(root)
    path = root / SPLITS_FILE
    listed = root / list_file.format(split=split) if list_file else None
    if path.is_file():
        wanted = _read_splits_json(path, split)
    elif listed is not None and listed.is_file():
        path = listed
        wanted = [line.strip() for line in listed.read_text(errors="replace").splitlines()
                  if line.strip()]
    else:
        also = f" or {listed.name}" if listed is not None else ""
        raise InputError(f"split {split!r} requested but {path}{also} does not exist; write "
                         '{"train": [room ids], "val": [...], "test": [...]} there')
    found = set(rooms)
    missing = [r for r in wanted if r not in found]
    if missing:
        raise InputError(f"{path}: split {split!r} names {len(missing)} rooms not under "
                         f"{root}, e.g. {', '.join(missing[:3])}")
    keep = set(wanted)
    return [r for r in rooms if r in keep]


def _read_splits_json(path: Path, split: str) -> list[str]:
    try:
        splits = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(splits, dict) or split not in splits:
        valid = ", ".join(splits) if isinstance(splits, dict) else "none"
        raise InputError(f"split {split!r} not in {path}; it has: {valid}")
    return [str(r) for r in splits[split]]
