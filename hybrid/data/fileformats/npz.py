"""NPZ: named arrays ``xyz rgb normals labels instances`` (per point), ``scene`` and
``name`` (scalars) and any extra per-point array. Georeferenced coordinates are stored
as float64, exactly as the cloud holds them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybrid.data.cloud import LabeledCloud
from hybrid.data.fileformats.common import CANONICAL_FIELDS, Fields, load_npz, log
from hybrid.errors import InputError


def read(path: Path) -> tuple[Fields, dict]:
    arrays = load_npz(path)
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


def write(tmp: Path, fields: Fields, cloud: LabeledCloud, binary: bool) -> None:
    np.savez(tmp, **fields, scene=np.int64(cloud.scene), name=np.str_(cloud.name))
