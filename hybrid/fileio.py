"""Atomic output: write to a temporary file beside the target, then rename; and the
checks every command runs on its paths before any work.

A crash or a bad input never leaves a half-written output under the final name, and an
output never replaces an input.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hybrid.errors import InputError


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it to ``path`` on success.

    ``suffix`` defaults to the target's suffix, so libraries that dispatch on the
    extension (plyfile, laspy, numpy, torch) write the right format.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates 0600 files; outputs get the usual permissions (0666 & ~umask)
    umask = os.umask(0)
    os.umask(umask)
    tmp_path.chmod(0o666 & ~umask)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_atomic(path: str | os.PathLike, writer: Callable[[Path], Any]) -> Path:
    """Call ``writer(tmp_path)`` and rename the result to ``path``."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def write_json(path: str | os.PathLike, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    return write_atomic(path, lambda p: p.write_text(json.dumps(data, indent=2, default=_jsonable)))


def _jsonable(value: Any) -> Any:
    # numpy scalars/arrays and paths in reports
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def check_input_file(path: str | os.PathLike, what: str, hint: str = "") -> Path:
    """Refuse a missing input or a folder where a file is expected.

    Parameters
    ----------
    path : path
        The input.
    what : str
        What it is, for the message (e.g. ``"checkpoint"``).
    hint : str, optional
        Appended to the message for a folder, e.g. which file inside it to pass.

    Raises
    ------
    InputError
        ``"<what> PATH does not exist"`` or ``"<what> PATH is a folder, not a file"``.
    """
    path = Path(path)
    if path.is_dir():
        inside = sorted(p.name for p in path.iterdir() if p.is_file())[:3]
        found = f" (it holds {', '.join(inside)}{', ...' if len(inside) == 3 else ''})" \
            if inside else ""
        raise InputError(f"{what} {path} is a folder, not a file{found}; pass the file "
                         f"itself{hint}")
    if not path.is_file():
        raise InputError(f"{what} {path} does not exist")
    return path


def check_output_dir(path: str | os.PathLike, what: str = "output folder",
                     flag: str = "--out") -> Path:
    """Refuse an output folder that cannot be created or written, before any work.

    ``what`` and ``flag`` name the folder and its option in the message.

    Raises
    ------
    InputError
        When ``path`` is a file, lies under a file, or its nearest existing folder is
        not writable.
    """
    path = Path(path)
    problem = _unwritable(path)
    if problem:
        raise InputError(f"{what} {path} {problem}; choose another {flag}")
    return path


def _unwritable(folder: Path) -> str | None:
    """Why files cannot be created in ``folder`` (created if missing), or None."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        return "is a file" if existing == folder else f"lies under the file {existing}"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"is not writable ({existing} denies writing)"
    return None


def check_output_file(path: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (),
                      overwrite: bool | None = None, flag: str = "--out") -> Path:
    """Refuse an output file that is one of ``inputs``, exists (when ``overwrite`` is
    False; None allows replacing) or cannot be written, before any work.

    Raises
    ------
    InputError
        The message names ``flag`` and how to fix it.
    """
    path = Path(path)
    for source in inputs:
        if Path(source).exists() and path.exists() and path.resolve() == Path(source).resolve():
            raise InputError(f"{flag} {path} is the input file; inputs are never modified, "
                             f"choose another {flag}")
    if path.is_dir():
        raise InputError(f"{flag} {path} is a folder; give a file name")
    if overwrite is False and path.exists():
        raise InputError(f"{flag} {path} exists; pass --overwrite to replace it")
    problem = _unwritable(path.parent)
    if problem:
        raise InputError(f"{flag} {path} cannot be written: {path.parent} {problem}; choose "
                         f"another {flag}")
    return path
