"""Point-cloud files by extension: PLY, PCD, TXT/XYZ, NPY, NPZ, LAS/LAZ.

=========  ==========================================================================
.ply       ascii or binary (plyfile); vertex properties ``x y z red green blue nx ny nz
           label instance`` plus any extra scalar property (e.g. ``segment``)
.pcd       ascii or binary (own reader/writer); fields ``x y z rgb normal_x normal_y
           normal_z label instance`` plus extras; ``rgb``/``rgba`` packed as in PCL.
           ``binary_compressed`` is not supported
.txt .xyz  S3DIS rows ``x y z [r g b [label]]``, whitespace separated
.npy       an array of shape (N, 3), (N, 6) or (N, 7): ``x y z [r g b [label]]``
.npz       named arrays ``xyz rgb normals labels instances`` (per point), ``scene``
           and ``name`` (scalars) and any extra per-point array
.las .laz  laspy (LAZ through the lazrs backend); colours 16-bit, ``label``,
           ``instance``, ``nx ny nz`` and extras as extra-bytes dimensions
=========  ==========================================================================

Every reader returns the same canonical fields (:data:`CANONICAL_FIELDS`); every
writer goes through :func:`hybrid.fileio.write_atomic`, and readers never modify their
input. Missing, unknown, corrupt or truncated files raise :class:`InputError` with one
line that names the file and the problem.
"""

from __future__ import annotations

import io
import logging
import os
import re
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

import laspy
import numba
import numpy as np
import pandas as pd
from lazrs import LazrsError
from plyfile import PlyData, PlyElement, PlyParseError

from hybrid.data.cloud import LabeledCloud
from hybrid.data.formats import SUPPORTED_EXTENSIONS
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.errors import InputError
from hybrid.fileio import write_atomic

log = logging.getLogger(__name__)

#: Per-point fields of a :class:`LabeledCloud`, as :func:`read_fields` names them.
CANONICAL_FIELDS: tuple[str, ...] = ("xyz", "rgb", "normals", "labels", "instances")

#: Column names of each canonical field, per file family (the rest are extra fields).
_PLY_COLUMNS = {"xyz": ("x", "y", "z"), "rgb": ("red", "green", "blue"),
                "normals": ("nx", "ny", "nz"), "labels": ("label",), "instances": ("instance",)}
_PCD_COLUMNS = {**_PLY_COLUMNS, "rgb": ("rgb",),
                "normals": ("normal_x", "normal_y", "normal_z")}
_RESERVED = set(CANONICAL_FIELDS) | {c for cols in (_PLY_COLUMNS, _PCD_COLUMNS)
                                     for names in cols.values() for c in names} | {"rgba"}
_STORAGE = {"xyz": np.float32, "rgb": np.uint8, "normals": np.float32,
            "labels": np.int32, "instances": np.int32}
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_FLOAT_DECIMALS = 6  # ascii formats: micrometres for coordinates
# library errors that mean "this file is corrupt or truncated"
_READ_ERRORS = (ValueError, KeyError, IndexError, EOFError, OSError, zipfile.BadZipFile,
                PlyParseError, laspy.LaspyException, LazrsError)

Fields = dict[str, np.ndarray]


def read_fields(path: str | os.PathLike) -> Fields:
    """Every per-point field of a point-cloud file, as stored.

    Parameters
    ----------
    path : path
        A file with one of the extensions of :data:`SUPPORTED_EXTENSIONS`.

    Returns
    -------
    dict of str to ndarray
        ``"xyz"`` (N, 3) and, when present, ``"rgb"`` (N, 3) uint8, ``"normals"``
        (N, 3), ``"labels"`` (N,), ``"instances"`` (N,), plus every extra per-point
        field under its name in the file (e.g. ``"segment"``; PCD fields with COUNT > 1
        are (N, count)). Values are as stored: NaN coordinates are not checked here
        (:func:`read_cloud` does).

    Raises
    ------
    InputError
        Missing file, unknown extension, corrupt or truncated file.
    """
    return _read(Path(path))[0]


def read_cloud(path: str | os.PathLike, taxonomy: Taxonomy = DEFAULT_TAXONOMY) -> LabeledCloud:
    """Read a point-cloud file into a validated :class:`LabeledCloud`.

    Parameters
    ----------
    path : path
        ``.ply``, ``.pcd``, ``.txt``/``.xyz``, ``.npy``, ``.npz``, ``.las``/``.laz``.
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY
        The label space that stored labels index.

    Returns
    -------
    LabeledCloud
        Named after the file stem; the scene comes from ``.npz`` files only (else -1).
        Extra fields are not part of the cloud: use :func:`read_fields` for them.

    Raises
    ------
    InputError
        As :func:`read_fields`, and for empty clouds, NaN/inf coordinates or labels out
        of the taxonomy's range (the message starts with the file name).

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> cloud = LabeledCloud(np.zeros((2, 3)), labels=np.array([0, 2]))
    >>> path = write_cloud(pathlib.Path(tempfile.mkdtemp()) / "room.ply", cloud)
    >>> read_cloud(path).labels
    array([0, 2])
    """
    path = Path(path)
    fields, meta = _read(path)
    try:
        return LabeledCloud(
            xyz=fields["xyz"], rgb=fields.get("rgb"), normals=fields.get("normals"),
            labels=fields.get("labels"), instances=fields.get("instances"),
            scene=meta.get("scene", -1), name=meta.get("name", path.stem), taxonomy=taxonomy,
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_cloud(
    path: str | os.PathLike,
    cloud: LabeledCloud,
    extra: Mapping[str, np.ndarray] | None = None,
    binary: bool = True,
) -> Path:
    """Write a cloud (and extra per-point fields) atomically; the format follows the extension.

    Parameters
    ----------
    path : path
        Target file; its extension picks the format (:data:`SUPPORTED_EXTENSIONS`).
    cloud : LabeledCloud
        xyz, and rgb, normals, labels, instances when present.
    extra : mapping of str to ndarray of shape (n_points,), optional
        More per-point int/float fields, e.g. ``{"segment": ids}``; names must be
        identifiers and must not clash with the canonical column names.
    binary : bool, default=True
        PLY and PCD only: binary (little-endian) or ascii. TXT/XYZ are always text;
        NPY/NPZ/LAS/LAZ always binary. Ascii floats have 6 decimals.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    TXT/XYZ and NPY hold ``x y z [r g b [label]]`` only (black colours are written when
    a labeled cloud has none); fields they cannot hold are reported with a warning. PLY,
    PCD and LAS store integers as int32 (an extra field outside that range raises).
    LAS coordinates are quantised to 10 micrometres.

    Raises
    ------
    InputError
        Unknown extension, a non-LabeledCloud, or a bad ``extra`` field.
    """
    path = Path(path)
    writer = _WRITERS[_extension(path)][1]
    if not isinstance(cloud, LabeledCloud):
        raise InputError(f"write_cloud needs a LabeledCloud, got {type(cloud).__name__}")
    fields = {k: getattr(cloud, k) for k in CANONICAL_FIELDS if getattr(cloud, k) is not None}
    fields.update(_check_extra(extra, len(cloud)))
    if path.suffix.lower() in _TABLE_EXTENSIONS:
        dropped = [k for k in fields if k not in _TABLE_FIELDS]
        if dropped:
            log.warning("%s: the %s format holds x y z [r g b [label]] only; not written: %s",
                        path, path.suffix, ", ".join(dropped))
            fields = {k: v for k, v in fields.items() if k in _TABLE_FIELDS}
    write_atomic(path, lambda tmp: writer(tmp, fields, cloud, binary))
    log.debug("wrote %s (%d points, fields %s)", path, len(cloud), ", ".join(fields))
    return path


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


# --- dispatch and validation -----------------------------------------------------------


def _extension(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in _WRITERS:
        raise InputError(f"unsupported point-cloud extension {path.suffix or '(none)'!r} "
                         f"for {path}; supported: {', '.join(SUPPORTED_EXTENSIONS)}")
    return ext


def _read(path: Path) -> tuple[Fields, dict]:
    reader = _WRITERS[_extension(path)][0]
    if not path.is_file():
        raise InputError(f"no such file: {path}")
    try:
        fields, meta = reader(path)
    except InputError as exc:
        if str(path) in str(exc):
            raise
        raise InputError(f"{path}: {exc}") from None
    except _READ_ERRORS as exc:
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"cannot read {path}: corrupt or truncated {path.suffix} file "
                         f"({detail})") from None
    return fields, meta


def _check_extra(extra: Mapping[str, np.ndarray] | None, n: int) -> Fields:
    if extra is None:
        return {}
    if not isinstance(extra, Mapping):
        raise InputError(f"extra must be a mapping name -> array, got {type(extra).__name__}")
    out = {}
    for name, values in extra.items():
        if not isinstance(name, str) or not _NAME_RE.match(name) or name in _RESERVED:
            raise InputError(f"extra field name {name!r} is invalid: use an identifier that "
                             f"is not one of {', '.join(sorted(_RESERVED))}")
        values = np.asarray(values)
        if values.shape != (n,):
            raise InputError(f"extra field {name!r} must have shape ({n},), got {values.shape}")
        if values.dtype == bool:
            values = values.astype(np.uint8)
        if values.dtype.kind not in "iuf":
            raise InputError(f"extra field {name!r} must be int or float, got {values.dtype}")
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            raise InputError(f"extra field {name!r} has NaN/inf values")
        out[name] = values
    return out


def _storage(name: str, values: np.ndarray) -> np.ndarray:
    """A field as the fixed-width type files store (int32 for 64-bit integers)."""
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


def _split_columns(fields: Fields, scheme: Mapping[str, tuple[str, ...]]) -> Fields:
    """Canonical fields -> named 1-D columns (extras keep their own name)."""
    columns: Fields = {}
    for name, values in fields.items():
        values = _storage(name, values)
        names = scheme.get(name, (name,))
        if values.ndim == 1:
            columns[names[0]] = values
        else:
            columns.update(zip(names, values.T, strict=True))
    return columns


def _join_columns(columns: Fields, scheme: Mapping[str, tuple[str, ...]]) -> Fields:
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


# --- PLY -------------------------------------------------------------------------------


def ply_vertex_fields(ply: PlyData, path: str | os.PathLike = "") -> Fields:
    """The per-point fields of a parsed PLY file's ``vertex`` element.

    For loaders that read a PLY themselves (e.g. meshes with faces) and want the same
    field names as :func:`read_fields`. ``path`` is only used in error messages.

    Raises
    ------
    InputError
        If there is no ``vertex`` element or it lacks ``x``, ``y``, ``z``.
    """
    if "vertex" not in ply:
        raise InputError(f"{path} has no 'vertex' element")
    vertex = ply["vertex"].data
    # copies, so a memory-mapped input is released with the PlyData
    columns = {name: np.array(vertex[name]) for name in vertex.dtype.names
               if vertex.dtype[name].kind != "O"}  # list properties are not per point
    try:
        return _join_columns(columns, _PLY_COLUMNS)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_PLY_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int",
              "u4": "uint", "f4": "float", "f8": "double"}


def _read_ply(path: Path) -> tuple[Fields, dict]:
    with open(path, "rb") as stream:
        head = stream.read(1 << 16)
    ascii_vertices = _ascii_vertex_layout(head)
    if ascii_vertices is None:  # binary (memory-mapped, copy-on-write) or complex ascii
        return ply_vertex_fields(PlyData.read(str(path), mmap="c"), path), {}
    offset, n, dtype = ascii_vertices
    with open(path, "rb") as stream:
        stream.seek(offset)
        body = stream.read()
    values = _read_text_table(body, len(dtype), path) if n else np.empty((0, len(dtype)))
    if len(values) < n:
        raise InputError(f"{path} is truncated: header says {n} vertices, found {len(values)}")
    columns = {name: values[:n, i].astype(dtype[name]) for i, name in enumerate(dtype.names)}
    return _join_columns(columns, _PLY_COLUMNS), {}


def _ascii_vertex_layout(head: bytes) -> tuple[int, int, np.dtype] | None:
    """(body offset, vertex count, dtype) of an ascii PLY whose only data is scalar vertex
    properties; None for anything else (left to plyfile, which is slow on ascii)."""
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return None
    lines = head[:end].decode("ascii", errors="replace").splitlines()
    if not any(line.split()[:2] == ["format", "ascii"] for line in lines):
        return None
    elements = [line.split() for line in lines if line.startswith(("element", "property"))]
    if len(elements) < 2 or elements[0][:2] != ["element", "vertex"]:
        return None
    props = []
    for tokens in elements[1:]:
        if tokens[0] == "element":
            if int(tokens[2]) > 0:
                return None
            continue
        if len(tokens) != 3 or tokens[1] not in _PLY_TYPES:
            return None
        props.append((tokens[2], _PLY_TYPES[tokens[1]]))
    newline = head.find(b"\n", end)
    return newline + 1, int(elements[0][2]), np.dtype(props)


def _write_ply(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    columns = _split_columns(fields, _PLY_COLUMNS)
    if binary:
        PlyData([PlyElement.describe(_records(columns, len(cloud)), "vertex")],
                byte_order="<").write(str(tmp))
        return
    header = "\n".join(["ply", "format ascii 1.0", f"element vertex {len(cloud)}"]
                       + [f"property {_PLY_NAMES[v.dtype.str[1:]]} {k}"
                          for k, v in columns.items()] + ["end_header", ""])
    tmp.write_bytes(header.encode("ascii") + _format_columns(list(columns.values())))


def _records(columns: Fields, n: int) -> np.ndarray:
    """Named columns as one little-endian structured array (binary PLY/PCD rows)."""
    table = np.empty(n, dtype=[(k, v.dtype.newbyteorder("<")) for k, v in columns.items()])
    for name, values in columns.items():
        table[name] = values
    return table


# --- PCD -------------------------------------------------------------------------------

_PCD_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2",
              ("I", 4): "<i4", ("I", 8): "<i8", ("U", 1): "u1", ("U", 2): "<u2",
              ("U", 4): "<u4", ("U", 8): "<u8"}


def _read_pcd(path: Path) -> tuple[Fields, dict]:
    data = path.read_bytes()
    header, body = _pcd_header(path, data)
    names, counts = header["FIELDS"], [int(c) for c in header["COUNT"]]
    types = zip(header["TYPE"], header["SIZE"], counts, strict=True)
    dtype = np.dtype([(f"f{i}", _PCD_TYPES[(t, int(s))], (c,))
                      for i, (t, s, c) in enumerate(types)])
    n = int(header["POINTS"][0])
    kind = header["DATA"][0].lower()
    if kind == "binary":
        if len(body) < n * dtype.itemsize:
            raise InputError(f"{path} is truncated: {n} points need {n * dtype.itemsize} "
                             f"data bytes, found {len(body)}")
        table = np.frombuffer(body, dtype=dtype, count=n)
        raw = [table[f"f{i}"] for i in range(len(names))]
    elif kind == "ascii":
        values = _read_text_table(body, sum(counts), path) if n else np.empty((0, sum(counts)))
        if len(values) < n:
            raise InputError(f"{path} is truncated: header says {n} points, found {len(values)}")
        split = np.split(values[:n], np.cumsum(counts)[:-1], axis=1)
        raw = [col.astype(dtype[i].base) for i, col in enumerate(split)]
    else:
        raise InputError(f"{path}: PCD 'DATA {kind}' is not supported; convert it to binary "
                         "or ascii (e.g. pcl_convert_pcd_ascii_binary)")
    columns = {}
    for name, col in zip(names, raw, strict=True):
        if name == "_":  # PCL padding
            continue
        col = col[:, 0] if col.shape[1] == 1 else col
        if name in ("rgb", "rgba"):
            packed = col.view(np.uint32) if col.dtype.kind == "f" else col.astype(np.uint32)
            col = np.column_stack([(packed >> s) & 255 for s in (16, 8, 0)]).astype(np.uint8)
            name = "rgb"
        columns[name] = col
    return _join_columns(columns, _PCD_COLUMNS), {}


def _pcd_header(path: Path, data: bytes) -> tuple[dict[str, list[str]], bytes]:
    match = re.search(rb"(?:^|\n)DATA[ \t]+[A-Za-z_]+[ \t]*\r?(?:\n|$)", data)
    if match is None:
        raise InputError(f"{path} is not a PCD file: no 'DATA' header line")
    try:
        text = data[:match.end()].decode("ascii")
    except UnicodeDecodeError:
        raise InputError(f"{path}: PCD header is not ascii text") from None
    header = {}
    for line in text.splitlines():
        parts = line.split()
        if parts and not parts[0].startswith("#"):
            header[parts[0].upper()] = parts[1:]
    missing = [k for k in ("FIELDS", "SIZE", "TYPE") if k not in header]
    if missing:
        raise InputError(f"{path}: PCD header lacks {', '.join(missing)}")
    k = len(header["FIELDS"])
    header.setdefault("COUNT", ["1"] * k)
    if "POINTS" not in header:
        width, height = (int(header.get(key, ["0"])[0]) for key in ("WIDTH", "HEIGHT"))
        header["POINTS"] = [str(width * max(height, 1))]
    if any(len(header[key]) != k for key in ("SIZE", "TYPE", "COUNT")):
        raise InputError(f"{path}: PCD header FIELDS, SIZE, TYPE and COUNT differ in length")
    bad = [f"{t}{s}" for t, s in zip(header["TYPE"], header["SIZE"], strict=True)
           if (t, int(s)) not in _PCD_TYPES]
    if bad:
        raise InputError(f"{path}: unsupported PCD field types {', '.join(bad)}")
    return header, data[match.end():]


def _write_pcd(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    columns = _split_columns({k: v for k, v in fields.items() if k != "rgb"}, _PCD_COLUMNS)
    if "rgb" in fields:  # packed as PCL and Open3D do: 0x00RRGGBB, TYPE U
        rgb = fields["rgb"].astype(np.uint32)
        packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
        items = list(columns.items())
        columns = dict(items[:3] + [("rgb", packed)] + items[3:])
    n = len(cloud)
    header = "\n".join([
        "# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7",
        "FIELDS " + " ".join(columns),
        "SIZE " + " ".join(str(v.dtype.itemsize) for v in columns.values()),
        "TYPE " + " ".join({"f": "F", "i": "I", "u": "U"}[v.dtype.kind] for v in columns.values()),
        "COUNT " + " ".join("1" for _ in columns), f"WIDTH {n}", "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {n}", f"DATA {'binary' if binary else 'ascii'}", "",
    ]).encode("ascii")
    if binary:
        body = _records(columns, n).tobytes()
    else:
        body = _format_columns(list(columns.values()))
    tmp.write_bytes(header + body)


# --- TXT / XYZ / NPY: x y z [r g b [label]] ----------------------------------------------

_TABLE_FIELDS = ("xyz", "rgb", "labels")
_TABLE_EXTENSIONS = (".txt", ".xyz", ".npy")


def _read_text_table(data: bytes | Path, ncols: int | None, path: Path) -> np.ndarray:
    source = io.BytesIO(data) if isinstance(data, bytes) else data
    try:
        table = pd.read_csv(source, sep=r"\s+", header=None, dtype=np.float64, engine="c")
    except pd.errors.EmptyDataError:
        return np.empty((0, ncols or 3))
    if ncols is not None and table.shape[1] != ncols:
        raise InputError(f"{path}: expected {ncols} columns per row, found {table.shape[1]}")
    return table.to_numpy()


def _table_fields(table: np.ndarray, path: Path) -> Fields:
    if table.ndim != 2 or table.shape[1] not in (3, 6, 7):
        raise InputError(f"{path}: expected rows x y z [r g b [label]] (3, 6 or 7 columns), "
                         f"got shape {table.shape}")
    fields = {"xyz": table[:, :3]}
    if table.shape[1] >= 6:
        fields["rgb"] = np.clip(np.rint(table[:, 3:6]), 0, 255).astype(np.uint8)
    if table.shape[1] == 7:
        labels = table[:, 6]
        if not (np.isfinite(labels) & (labels == np.rint(labels))).all():
            raise InputError(f"{path}: column 7 (label) must hold integers")
        fields["labels"] = labels.astype(np.int64)
    return fields


def _table_columns(fields: Fields) -> list[np.ndarray]:
    n = len(fields["xyz"])
    columns = [fields["xyz"]]
    if "rgb" in fields or "labels" in fields:
        columns.append(fields.get("rgb", np.zeros((n, 3), np.uint8)))
    if "labels" in fields:
        columns.append(fields["labels"][:, None])
    return columns


def _read_txt(path: Path) -> tuple[Fields, dict]:
    return _table_fields(_read_text_table(path, None, path), path), {}


def _write_txt(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    tmp.write_bytes(_format_columns(_table_columns(fields)))


def _read_npy(path: Path) -> tuple[Fields, dict]:
    table = np.load(path, allow_pickle=False)
    if table.dtype.kind not in "iuf":
        raise InputError(f"{path}: expected a numeric array, got dtype {table.dtype}")
    return _table_fields(table.astype(np.float64), path), {}


def _write_npy(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    columns = _table_columns(fields)
    np.save(tmp, np.column_stack([c.astype(np.float64) for c in columns]))


def _format_columns(columns: list[np.ndarray]) -> bytes:
    table = np.column_stack([c.reshape(len(c), -1) for c in columns])
    decimals = np.concatenate([np.full(c.reshape(len(c), -1).shape[1],
                                       _FLOAT_DECIMALS if c.dtype.kind == "f" else 0)
                               for c in columns])
    return format_rows(table, decimals)[0]


# --- NPZ -------------------------------------------------------------------------------


def _read_npz(path: Path) -> tuple[Fields, dict]:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files}
    if "xyz" not in arrays:
        raise InputError(f"{path} has no 'xyz' array (found: {', '.join(arrays) or 'none'})")
    meta = {}
    if "scene" in arrays:
        meta["scene"] = int(arrays.pop("scene"))
    if "name" in arrays:
        meta["name"] = str(arrays.pop("name"))
    n = len(arrays["xyz"])
    fields = {}
    for name, values in arrays.items():
        if values.ndim >= 1 and len(values) == n:
            fields[name] = values
        elif name in CANONICAL_FIELDS:
            raise InputError(f"{path}: {name!r} has shape {values.shape} but xyz has {n} rows")
        else:
            log.warning("%s: skipping array %r of shape %s (not one value per point)",
                        path, name, values.shape)
    return fields, meta


def _write_npz(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    np.savez(tmp, **fields, scene=np.int64(cloud.scene), name=np.str_(cloud.name))


# --- LAS / LAZ -------------------------------------------------------------------------

_LAS_COLUMNS = {**_PLY_COLUMNS, "xyz": ("x", "y", "z")}
_LAS_SCALE = 1e-5  # metres per coordinate unit


def _read_las(path: Path) -> tuple[Fields, dict]:
    las = laspy.read(path)
    columns = {"x": np.asarray(las.x), "y": np.asarray(las.y), "z": np.asarray(las.z)}
    for name in las.point_format.dimension_names:
        if name not in ("X", "Y", "Z"):
            columns[name] = np.asarray(las[name])
    if "red" in columns:
        rgb = np.column_stack([columns[c] for c in ("red", "green", "blue")])
        if rgb.size and rgb.max() > 255:  # 16-bit colours (the LAS convention)
            rgb = np.rint(rgb / 257.0)
        for i, c in enumerate(("red", "green", "blue")):
            columns[c] = rgb[:, i].astype(np.uint8)
    return _join_columns(columns, _LAS_COLUMNS), {}


def _write_las(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    columns = _split_columns(fields, _LAS_COLUMNS)
    header = laspy.LasHeader(point_format=7 if "rgb" in fields else 6, version="1.4")
    header.offsets = fields["xyz"].min(axis=0).astype(np.float64)
    header.scales = np.full(3, _LAS_SCALE)
    # extras named like a standard dimension (intensity, classification, ...) fill it
    standard = {"x", "y", "z"} | set(header.point_format.dimension_names)
    header.add_extra_dims([laspy.ExtraBytesParams(name, type=values.dtype)
                           for name, values in columns.items() if name not in standard])
    las = laspy.LasData(header)
    for name, values in columns.items():
        if name in ("red", "green", "blue"):
            values = values.astype(np.uint16) * 257
        las[name] = values.astype(np.float64) if name in ("x", "y", "z") else values
    las.write(str(tmp))


_Reader = Callable[[Path], tuple[Fields, dict]]
_Writer = Callable[[Path, Fields, LabeledCloud, bool], None]
_WRITERS: dict[str, tuple[_Reader, _Writer]] = {
    ".ply": (_read_ply, _write_ply), ".pcd": (_read_pcd, _write_pcd),
    ".txt": (_read_txt, _write_txt), ".xyz": (_read_txt, _write_txt),
    ".npy": (_read_npy, _write_npy), ".npz": (_read_npz, _write_npz),
    ".las": (_read_las, _write_las), ".laz": (_read_las, _write_las),
}
# hybrid.data.formats.SUPPORTED_EXTENSIONS lists these keys (tests/hybrid/test_io.py checks)
