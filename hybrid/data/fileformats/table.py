"""Tables of rows ``x y z [r g b [label]]``: TXT/XYZ (S3DIS-style text, whitespace
separated) and NPY (an array of shape (N, 3), (N, 6) or (N, 7))."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybrid.data.cloud import LabeledCloud
from hybrid.data.fileformats.common import Fields, format_columns, load_npy, read_text_table
from hybrid.errors import InputError

#: The fields a table holds; :func:`hybrid.data.io.write_cloud` warns about the rest.
TABLE_FIELDS = ("xyz", "rgb", "labels")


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


def read_txt(path: Path) -> tuple[Fields, dict]:
    return _table_fields(read_text_table(path, None, path), path), {}


def write_txt(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    tmp.write_bytes(format_columns(_table_columns(fields)))


def read_npy(path: Path) -> tuple[Fields, dict]:
    table = load_npy(path)
    if table.dtype.kind not in "iuf":
        raise InputError(f"{path}: expected a numeric array, got dtype {table.dtype}")
    return _table_fields(table.astype(np.float64), path), {}


def write_npy(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    columns = _table_columns(fields)
    np.save(tmp, np.column_stack([c.astype(np.float64) for c in columns]))
