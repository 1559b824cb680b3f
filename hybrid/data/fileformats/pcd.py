"""PCD (PCL's format), ``DATA ascii``, ``binary`` and ``binary_compressed`` (LZF, through
python-lzf): fields ``x y z rgb normal_x normal_y normal_z label instance`` plus extras;
``rgb``/``rgba`` packed as in PCL. Invalid points of organised scans are NaN in PCL;
:func:`hybrid.data.io.read_cloud` drops them and reports how many."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import lzf
import numpy as np

from hybrid.data.cloud import LabeledCloud
from hybrid.data.fileformats.common import (
    PCD_COLUMNS,
    Fields,
    check_declared_size,
    format_columns,
    join_columns,
    read_text_table,
    records,
    split_columns,
)
from hybrid.errors import InputError

_PCD_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2",
              ("I", 4): "<i4", ("I", 8): "<i8", ("U", 1): "u1", ("U", 2): "<u2",
              ("U", 4): "<u4", ("U", 8): "<u8"}
# LZF turns at most 264 repeated bytes into a 3-byte reference: a larger declared ratio
# is a corrupt header, refused before allocating the output
_LZF_MAX_RATIO = 100


def read(path: Path) -> tuple[Fields, dict]:
    data = path.read_bytes()
    header, body = _pcd_header(path, data)
    names, counts = header["FIELDS"], [int(c) for c in header["COUNT"]]
    types = zip(header["TYPE"], header["SIZE"], counts, strict=True)
    dtype = np.dtype([(f"f{i}", _PCD_TYPES[(t, int(s))], (c,))
                      for i, (t, s, c) in enumerate(types)])
    n = int(header["POINTS"][0])
    kind = header["DATA"][0].lower()
    if kind == "binary":
        check_declared_size(path, f"{n} points of {dtype.itemsize} bytes", n * dtype.itemsize,
                            len(body))
        table = np.frombuffer(body, dtype=dtype, count=n)
        raw = [table[f"f{i}"] for i in range(len(names))]
    elif kind == "binary_compressed":
        raw = _decompress(path, body, n, dtype)
    elif kind == "ascii":
        values = read_text_table(body, sum(counts), path) if n else np.empty((0, sum(counts)))
        if len(values) < n:
            raise InputError(f"{path} is truncated: header says {n} points, found {len(values)}")
        split = np.split(values[:n], np.cumsum(counts)[:-1], axis=1)
        raw = [col.astype(dtype[i].base) for i, col in enumerate(split)]
    else:
        raise InputError(f"PCD 'DATA {kind}' is not a PCD data kind; expected ascii, binary "
                         "or binary_compressed")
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
    width, height = (int(header.get(key, ["0"])[0]) for key in ("WIDTH", "HEIGHT"))
    shape = f"organised {width}x{height} scan" if height > 1 else "PCL invalid points"
    return join_columns(columns, PCD_COLUMNS), {"invalid_nan": shape}


def _decompress(path: Path, body: bytes, n: int, dtype: np.dtype) -> list[np.ndarray]:
    """The fields of a ``binary_compressed`` body: two uint32 sizes, then LZF data that
    holds each field for all points in turn (PCL's column-major layout)."""
    if len(body) < 8:
        raise InputError(f"{path} is truncated: no compressed-data sizes after the header")
    packed, unpacked = struct.unpack("<II", body[:8])
    check_declared_size(path, "a compressed block", packed, len(body) - 8)
    if unpacked != n * dtype.itemsize:
        raise InputError(f"{path}: the compressed block unpacks to {unpacked} bytes but "
                         f"{n} points of {dtype.itemsize} bytes need {n * dtype.itemsize}; "
                         "the file is corrupt")
    check_declared_size(path, f"{n} points of {dtype.itemsize} bytes", unpacked,
                        packed * _LZF_MAX_RATIO)
    data = lzf.decompress(body[8:8 + packed], unpacked) if unpacked else b""
    if data is None or len(data) != unpacked:
        raise InputError(f"{path}: the compressed block does not unpack to {unpacked} bytes; "
                         "the file is corrupt")
    raw, start = [], 0
    for i in range(len(dtype)):
        field = dtype[i]
        size = n * field.itemsize
        raw.append(np.frombuffer(data, dtype=field.base, count=n * field.shape[0],
                                 offset=start).reshape(n, field.shape[0]))
        start += size
    return raw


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


def write(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool,
          compress: bool = False) -> None:
    columns = split_columns({k: v for k, v in fields.items() if k != "rgb"}, PCD_COLUMNS)
    if "rgb" in fields:  # packed as PCL and Open3D do: 0x00RRGGBB, TYPE U
        rgb = fields["rgb"].astype(np.uint32)
        packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
        items = list(columns.items())
        columns = dict(items[:3] + [("rgb", packed)] + items[3:])
    n = len(fields["xyz"])
    kind = "binary_compressed" if compress else "binary" if binary else "ascii"
    header = "\n".join([
        "# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7",
        "FIELDS " + " ".join(columns),
        "SIZE " + " ".join(str(v.dtype.itemsize) for v in columns.values()),
        "TYPE " + " ".join({"f": "F", "i": "I", "u": "U"}[v.dtype.kind] for v in columns.values()),
        "COUNT " + " ".join("1" for _ in columns), f"WIDTH {n}", "HEIGHT 1",
        "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {n}", f"DATA {kind}", "",
    ]).encode("ascii")
    if compress:
        # column-major, each column little-endian, as PCL writes it
        data = b"".join(v.astype(v.dtype.newbyteorder("<"), copy=False).tobytes()
                        for v in columns.values())
        # room for incompressible data (LZF adds at most one byte per 32)
        packed = lzf.compress(data, len(data) + len(data) // 32 + 64) if data else b""
        body = struct.pack("<II", len(packed), len(data)) + packed
    elif binary:
        body = records(columns, n).tobytes()
    else:
        body = format_columns(list(columns.values()))
    tmp.write_bytes(header + body)
