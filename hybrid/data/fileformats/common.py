"""What the format modules share: canonical fields and their column names, storage
types, size checks against the file, the text-table reader and the fast text writer."""

from __future__ import annotations

import io
import logging
import os
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import BinaryIO

import numba
import numpy as np

from hybrid.errors import InputError

#: The logger of every format module (tests and users filter on it).
log = logging.getLogger("hybrid.data.io")

#: Per-point fields of a :class:`~hybrid.data.cloud.LabeledCloud`, as readers name them.
CANONICAL_FIELDS: tuple[str, ...] = ("xyz", "rgb", "normals", "labels", "instances")

Fields = dict[str, np.ndarray]

#: Column names of each canonical field, per file family (the rest are extra fields).
PLY_COLUMNS = {"xyz": ("x", "y", "z"), "rgb": ("red", "green", "blue"),
               "normals": ("nx", "ny", "nz"), "labels": ("label",), "instances": ("instance",)}
PCD_COLUMNS = {**PLY_COLUMNS, "rgb": ("rgb",), "normals": ("normal_x", "normal_y", "normal_z")}
#: Names an extra field may not take.
RESERVED = set(CANONICAL_FIELDS) | {c for cols in (PLY_COLUMNS, PCD_COLUMNS)
                                    for names in cols.values() for c in names} | {"rgba"}
_STORAGE = {"rgb": np.uint8, "normals": np.float32, "labels": np.int32, "instances": np.int32}
FLOAT_DECIMALS = 6  # ascii formats: micrometres for coordinates
#: What an extra field name must look like (an identifier: every format can store it).
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def check_declared_size(path: str | os.PathLike, what: str, needed: int, available: int) -> None:
    """Refuse a header that declares more data than the file holds, before allocating.

    Parameters
    ----------
    path : path
        The file, for the message.
    what : str
        What the header declares, e.g. ``"4000000000 points of 30 bytes"``.
    needed, available : int
        Bytes the declaration needs and bytes the file has for them.

    Raises
    ------
    InputError
        When ``needed > available`` (a corrupt or hostile header).
    """
    if needed > available:
        raise InputError(f"{path}: the header declares {what} ({needed:,} bytes) but the file "
                         f"holds {available:,}; the file is corrupt or truncated")


def storage(name: str, values: np.ndarray) -> np.ndarray:
    """A field as the fixed-width type files store (int32 for 64-bit integers; xyz stays
    float64 when it is, for georeferenced coordinates, else float32)."""
    if name == "xyz":
        return values if values.dtype == np.float64 else values.astype(np.float32, copy=False)
    if name in _STORAGE:
        return values.astype(_STORAGE[name], copy=False)
    if values.dtype.kind == "f" and values.dtype.itemsize < 4:
        return values.astype(np.float32)
    if values.dtype.itemsize == 8 and values.dtype.kind in "iu":
        info = np.iinfo(np.int32)
        if values.size and (values.min() < info.min or values.max() > info.max):
            raise InputError(f"extra field {name!r} exceeds the int32 range that PLY/PCD/LAS "
                             "store; write .npz instead")
        return values.astype(np.int32)
    return values


def split_columns(fields: Fields, scheme: Mapping[str, tuple[str, ...]]) -> Fields:
    """Canonical fields -> named 1-D columns (extras keep their own name)."""
    columns: Fields = {}
    for name, values in fields.items():
        values = storage(name, values)
        names = scheme.get(name, (name,))
        if values.ndim == 1:
            columns[names[0]] = values
        else:
            columns.update(zip(names, values.T, strict=True))
    return columns


def join_columns(columns: Fields, scheme: Mapping[str, tuple[str, ...]]) -> Fields:
    """Named columns -> canonical fields (present when all their columns are) + extras."""
    fields: Fields = {}
    used: set[str] = set()
    for name, names in scheme.items():
        if all(c in columns for c in names):
            parts = [columns[c] for c in names]
            fields[name] = parts[0] if len(parts) == 1 else np.column_stack(parts)
            used.update(names)
    if "xyz" not in fields:
        raise InputError(f"no x, y, z columns (found: {', '.join(columns) or 'none'})")
    fields.update((k, v) for k, v in columns.items() if k not in used)
    return fields


def records(columns: Fields, n: int) -> np.ndarray:
    """Named columns as one little-endian structured array (binary PLY/PCD rows)."""
    table = np.empty(n, dtype=[(k, v.dtype.newbyteorder("<")) for k, v in columns.items()])
    for name, values in columns.items():
        table[name] = values
    return table


def drop_invalid_points(fields: Fields, path: Path, why: str) -> Fields:
    """Drop the points whose coordinates are NaN/inf (the invalid points of organised
    scans), reporting how many; every per-point field loses the same rows."""
    valid = np.isfinite(fields["xyz"]).all(axis=1)
    dropped = int(len(valid) - valid.sum())
    if not dropped:
        return fields
    log.warning("%s: dropped %d of %d points with NaN coordinates (%s)", path, dropped,
                len(valid), why)
    return {name: values[valid] for name, values in fields.items()}


# --- text tables ----------------------------------------------------------------------


def read_text_table(data: bytes | Path, ncols: int | None, path: Path) -> np.ndarray:
    """Whitespace-separated numbers, one row per non-blank line.

    Raises
    ------
    InputError
        A row with another number of values than the first (with its line number), or
        rows of ``ncols`` values expected and another count found.
    """
    import pandas as pd  # here: only text clouds need its parser

    raw = data if isinstance(data, bytes) else data.read_bytes()
    try:
        table = pd.read_csv(io.BytesIO(raw), sep=r"\s+", header=None, dtype=np.float64,
                            engine="c").to_numpy()
    except pd.errors.EmptyDataError:
        return np.empty((0, ncols or 3))
    if np.isnan(table).any():  # pandas fills the missing values of short rows with NaN
        _check_ragged(raw, path)
    if ncols is not None and table.shape[1] != ncols:
        raise InputError(f"{path}: expected {ncols} columns per row, found {table.shape[1]}")
    return table


def _check_ragged(raw: bytes, path: Path) -> None:
    """Raise on the first line whose value count differs from the first non-blank line's."""
    chars = np.frombuffer(raw, dtype=np.uint8)
    blank = np.isin(chars, np.frombuffer(b" \t\r\n\v\f", dtype=np.uint8))
    starts = np.flatnonzero(~blank & np.concatenate([[True], blank[:-1]]))  # value starts
    newlines = np.flatnonzero(chars == 10)
    # 0-based line of each value: the newlines before it (memory per value, not per byte)
    counts = np.bincount(np.searchsorted(newlines, starts), minlength=len(newlines) + 1)
    used = np.flatnonzero(counts)
    bad = used[counts[used] != counts[used[0]]]
    if len(bad):
        raise InputError(f"{path}: line {bad[0] + 1} has {counts[bad[0]]} values but line "
                         f"{used[0] + 1} has {counts[used[0]]}; every row needs the same "
                         "columns")


def format_columns(columns: list[np.ndarray]) -> bytes:
    """Columns (1-D or 2-D arrays of equal length) as text rows; floats get
    :data:`FLOAT_DECIMALS` decimals, integers none."""
    table = np.column_stack([c.reshape(len(c), -1) for c in columns])
    decimals = np.concatenate([np.full(c.reshape(len(c), -1).shape[1],
                                       FLOAT_DECIMALS if c.dtype.kind == "f" else 0)
                               for c in columns])
    return format_rows(table, decimals)[0]


def format_rows(columns: np.ndarray, decimals: np.ndarray) -> tuple[bytes, np.ndarray]:
    """Format a numeric table as whitespace-separated text, one row per line.

    Parameters
    ----------
    columns : ndarray of shape (n_rows, n_cols), float or int
        The values; must be finite.
    decimals : sequence of int, length n_cols
        Fixed number of decimals per column (0 = integer, e.g. colours).

    Returns
    -------
    text : bytes
        ASCII rows ``v0 v1 ... v{k-1}\\n``.
    offsets : ndarray of shape (n_rows + 1,), int64
        Byte offset of each row start; ``text[offsets[i]:offsets[j]]`` is rows i..j-1.

    Notes
    -----
    Values are scaled by ``10**decimals`` and rounded with ``np.rint`` (half to even), so a
    value may differ from ``"%.3f"`` formatting in the last digit where binary floating
    point sits exactly on a half. A numba kernel writes the digits (about 0.3 s per
    million 6-column rows, several times faster than ``np.savetxt``).
    """
    decimals = np.asarray(decimals, dtype=np.int64)
    scaled = np.rint(np.asarray(columns, dtype=np.float64) * 10.0 ** decimals).astype(np.int64)
    lengths = _row_lengths(scaled, decimals)
    offsets = np.zeros(len(scaled) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    out = np.empty(int(offsets[-1]), dtype=np.uint8)
    _fill_rows(scaled, decimals, offsets, out)
    return out.tobytes(), offsets


@numba.njit(cache=True)
def _row_lengths(values: np.ndarray, decimals: np.ndarray) -> np.ndarray:  # pragma: no cover
    n, k = values.shape
    lengths = np.empty(n, dtype=np.int64)
    for i in range(n):
        total = k  # k - 1 separators and the newline
        for j in range(k):
            v = values[i, j]
            if v < 0:
                total += 1
                v = -v
            digits = 1
            while v >= 10:
                v //= 10
                digits += 1
            d = decimals[j]
            total += max(digits, d + 1) + (1 if d > 0 else 0)
        lengths[i] = total
    return lengths


@numba.njit(cache=True)
def _fill_rows(values: np.ndarray, decimals: np.ndarray, offsets: np.ndarray,
               out: np.ndarray) -> None:  # pragma: no cover
    n, k = values.shape
    for i in range(n):
        pos = offsets[i + 1] - 1
        out[pos] = 10  # '\n'
        for j in range(k - 1, -1, -1):
            v = values[i, j]
            negative = v < 0
            if negative:
                v = -v
            for _ in range(decimals[j]):  # fractional digits, right to left
                pos -= 1
                out[pos] = 48 + v % 10
                v //= 10
            if decimals[j] > 0:
                pos -= 1
                out[pos] = 46  # '.'
            while True:  # integer digits, at least one
                pos -= 1
                out[pos] = 48 + v % 10
                v //= 10
                if v == 0:
                    break
            if negative:
                pos -= 1
                out[pos] = 45  # '-'
            if j > 0:
                pos -= 1
                out[pos] = 32  # ' '



# --- numpy files ------------------------------------------------------------------------

#: Deflate turns at most 258 bytes into about 2 bits: a larger ratio is a lying header.
_DEFLATE_MAX_RATIO = 1032


def check_npy_header(stream: BinaryIO, path: str | os.PathLike, name: str,
                     available: int) -> None:
    """Read the header of the ``.npy`` data at ``stream``'s position and refuse an array
    that needs more bytes than ``available`` (or holds Python objects) before numpy
    allocates it.

    Raises
    ------
    InputError
        A declared shape larger than the data, or an object array.
    """
    try:
        version = np.lib.format.read_magic(stream)
        read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                       else np.lib.format.read_array_header_2_0)
        shape, _, dtype = read_header(stream)
    except (ValueError, OSError, SyntaxError) as exc:
        raise InputError(f"{path}: {name} is not a readable .npy array ({exc})") from None
    if dtype.hasobject:
        raise InputError(f"{path}: {name} holds Python objects, which are never loaded "
                         "(save plain numeric arrays)")
    needed = int(np.prod(shape, dtype=object)) * dtype.itemsize
    check_declared_size(path, f"{name} of shape {shape} and dtype {dtype}", needed,
                        available - stream.tell())


def load_npy(path: Path) -> np.ndarray:
    """``np.load`` of a ``.npy`` file, its declared size checked first."""
    with open(path, "rb") as stream:
        check_npy_header(stream, path, "the array", path.stat().st_size)
    return np.load(path, allow_pickle=False)


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` file, each declared size checked against its member's
    size before numpy allocates it (no pickles).

    Raises
    ------
    InputError
        Not a zip archive, a member that is not an ``.npy`` array, or one whose header
        declares more data than the archive holds.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                # a member's stated size may lie too: bound it by what deflate can unpack
                available = info.file_size if info.compress_type == zipfile.ZIP_STORED else min(
                    info.file_size, info.compress_size * _DEFLATE_MAX_RATIO)
                name = f"array {info.filename.removesuffix('.npy')!r}"
                with archive.open(info) as member:
                    check_npy_header(member, path, name, available)
        with np.load(path, allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    except InputError:
        raise
    except (zipfile.BadZipFile, ValueError, EOFError, OSError) as exc:  # e.g. a bad CRC
        raise InputError(f"{path}: not a readable .npz file "
                         f"({' '.join(str(exc).split()) or type(exc).__name__})") from None
