"""PLY, ascii or binary (plyfile): vertex properties ``x y z red green blue nx ny nz
label instance`` plus any extra scalar property (e.g. ``segment``). Coordinates are
written as ``double`` when they are float64 (georeferenced clouds), else ``float``."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyElement

from hybrid.data.fileformats.common import (
    PLY_COLUMNS,
    Fields,
    format_columns,
    join_columns,
    read_text_table,
    records,
    split_columns,
)
from hybrid.errors import InputError

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_PLY_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int",
              "u4": "uint", "f4": "float", "f8": "double"}


def ply_vertex_fields(ply: PlyData, path: str | os.PathLike = "") -> Fields:
    """The per-point fields of a parsed PLY file's ``vertex`` element.

    For loaders that read a PLY themselves (e.g. meshes with faces) and want the same
    field names as :func:`hybrid.data.io.read_fields`. ``path`` is only used in error
    messages.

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
        return join_columns(columns, PLY_COLUMNS)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def read(path: Path) -> tuple[Fields, dict]:
    with open(path, "rb") as stream:
        head = stream.read(1 << 16)
    ascii_vertices = _ascii_vertex_layout(head)
    if ascii_vertices is None:  # binary (memory-mapped, copy-on-write) or complex ascii
        return ply_vertex_fields(PlyData.read(str(path), mmap="c"), path), {}
    offset, n, dtype = ascii_vertices
    with open(path, "rb") as stream:
        stream.seek(offset)
        body = stream.read()
    values = read_text_table(body, len(dtype), path) if n else np.empty((0, len(dtype)))
    if len(values) < n:
        raise InputError(f"{path} is truncated: header says {n} vertices, found {len(values)}")
    columns = {name: values[:n, i].astype(dtype[name]) for i, name in enumerate(dtype.names)}
    return join_columns(columns, PLY_COLUMNS), {}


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


def write(tmp: Path, fields: Fields, cloud: object, binary: bool) -> None:
    columns = split_columns(fields, PLY_COLUMNS)
    n = len(fields["xyz"])
    if binary:
        PlyData([PlyElement.describe(records(columns, n), "vertex")],
                byte_order="<").write(str(tmp))
        return
    header = "\n".join(["ply", "format ascii 1.0", f"element vertex {n}"]
                       + [f"property {_PLY_NAMES[v.dtype.str[1:]]} {k}"
                          for k, v in columns.items()] + ["end_header", ""])
    tmp.write_bytes(header.encode("ascii") + format_columns(list(columns.values())))
