"""LAS/LAZ (laspy; LAZ through the lazrs backend): colours 16-bit, ``label``,
``instance``, ``nx ny nz`` and extras as extra-bytes dimensions. Coordinates are read
in float64 (scale and offset applied); written with 10 micrometre units from the
cloud's minimum corner, or in the scale and offset of a template LAS file (the input),
which then stores the same integer coordinates as the input."""

from __future__ import annotations

from pathlib import Path

import laspy
import numpy as np

from hybrid.data.cloud import LabeledCloud
from hybrid.data.fileformats.common import (
    PLY_COLUMNS,
    Fields,
    check_declared_size,
    join_columns,
    split_columns,
)

_LAS_SCALE = 1e-5  # metres per coordinate unit
# LAZ packs a point record into a few bytes; a header declaring more than this many
# times the file size is corrupt (refused before laspy allocates the points)
_LAZ_MAX_RATIO = 500


def read(path: Path) -> tuple[Fields, dict]:
    with laspy.open(path) as reader:
        header = reader.header
        record = header.point_format.size
        count = header.point_count
        available = path.stat().st_size - header.offset_to_point_data
        if path.suffix.lower() == ".laz":
            available *= _LAZ_MAX_RATIO
        check_declared_size(path, f"{count} points of {record} bytes", count * record, available)
        las = reader.read()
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
    return join_columns(columns, PLY_COLUMNS), {}


def write(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool,
          template: Path | None = None) -> None:
    columns = split_columns(fields, PLY_COLUMNS)
    header = laspy.LasHeader(point_format=7 if "rgb" in fields else 6, version="1.4")
    header.offsets, header.scales = _units(fields["xyz"], template)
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


def _units(xyz: np.ndarray, template: Path | None) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, scales): the template's when its units reach every point within the
    int32 range of LAS coordinates, else 10 micrometres from the minimum corner."""
    low = xyz.min(axis=0).astype(np.float64)
    if template is not None and template.suffix.lower() in (".las", ".laz"):
        with laspy.open(template) as reader:
            offsets, scales = np.asarray(reader.header.offsets), np.asarray(reader.header.scales)
        units = np.abs(np.stack([low, xyz.max(axis=0)]) - offsets) / scales
        if (scales > 0).all() and units.max() < np.iinfo(np.int32).max:
            return offsets, scales
    return low, np.full(3, _LAS_SCALE)
