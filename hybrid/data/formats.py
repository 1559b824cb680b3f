"""The point-cloud file formats of :mod:`hybrid.data.io`, by extension: which module of
:mod:`hybrid.data.fileformats` reads and writes each one. Importing this loads nothing
heavy, so the command line can list them in ``--help``; a format's module (and its
library) loads on first use."""

from __future__ import annotations

import importlib
from collections.abc import Callable

#: extension -> (module of hybrid.data.fileformats, reader, writer or None if read-only)
FORMATS: dict[str, tuple[str, str, str | None]] = {
    ".ply": ("ply", "read", "write"),
    ".pcd": ("pcd", "read", "write"),
    ".txt": ("table", "read_txt", "write_txt"),
    ".xyz": ("table", "read_txt", "write_txt"),
    ".npy": ("table", "read_npy", "write_npy"),
    ".npz": ("npz", "read", "write"),
    ".las": ("las", "read", "write"),
    ".laz": ("las", "read", "write"),
    ".e57": ("e57", "read", None),
}

#: Extensions :func:`hybrid.data.io.read_cloud` understands (case-insensitive).
SUPPORTED_EXTENSIONS: tuple[str, ...] = tuple(FORMATS)
#: Extensions :func:`hybrid.data.io.write_cloud` writes (E57 is read only).
WRITABLE_EXTENSIONS: tuple[str, ...] = tuple(ext for ext, f in FORMATS.items() if f[2])


def format_function(extension: str, write: bool = False) -> Callable:
    """The reader (or writer) of a lower-case extension listed in :data:`FORMATS`."""
    module, reader, writer = FORMATS[extension]
    loaded = importlib.import_module(f"hybrid.data.fileformats.{module}")
    return getattr(loaded, writer if write else reader)
