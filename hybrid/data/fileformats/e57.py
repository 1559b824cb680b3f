"""ASTM E57 (pye57), read only: every scan of the file, in its pose (rotation and
translation applied), merged into one cloud; colour (scaled to 0-255 by the scan's
colour limits) and ``intensity`` (an extra field) when every scan has them. Points
flagged invalid are left out by pye57."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pye57

from hybrid.data.fileformats.common import Fields, check_declared_size, log
from hybrid.errors import InputError

_COLORS = ("colorRed", "colorGreen", "colorBlue")
# libE57's errors (bad signature, checksum, truncated pages) and pye57's own
_E57_ERRORS = (pye57.libe57.E57Exception, RuntimeError, ValueError)


def read(path: Path) -> tuple[Fields, dict]:
    try:
        e57 = pye57.E57(str(path))
    except _E57_ERRORS as exc:
        raise InputError(f"cannot read {path}: not a readable E57 file "
                         f"({' '.join(str(exc).split())})") from None
    try:
        if e57.scan_count == 0:
            raise InputError(f"{path} holds no scan (an E57 file with images only?)")
        headers = [e57.get_header(i) for i in range(e57.scan_count)]
        # a compressed vector holds at least one bit per point
        declared = sum(h.point_count for h in headers)
        check_declared_size(path, f"{declared} points in {len(headers)} scan(s)",
                            (declared + 7) // 8, path.stat().st_size)
        scans = [_read_scan(e57, i, h) for i, h in enumerate(headers)]
    except _E57_ERRORS as exc:
        raise InputError(f"cannot read {path}: corrupt E57 file "
                         f"({' '.join(str(exc).split())})") from None
    finally:
        e57.close()
    fields: Fields = {"xyz": np.concatenate([s["xyz"] for s in scans])}
    for name in ("rgb", "intensity"):
        having = sum(name in s for s in scans)
        if having == len(scans):
            fields[name] = np.concatenate([s[name] for s in scans])
        elif having:
            log.warning("%s: %d of %d scans have %s; it is left out", path, having,
                        len(scans), name)
    return fields, {"invalid_nan": "E57 invalid points"}


def _read_scan(e57: pye57.E57, index: int, header: pye57.ScanHeader) -> Fields:
    data = e57.read_scan(index, intensity=True, colors=True, ignore_missing_fields=True,
                         transform=True)
    scan: Fields = {"xyz": np.column_stack([data[f"cartesian{c}"] for c in "XYZ"])}
    if all(c in data for c in _COLORS):
        top = _color_maximum(header)
        rgb = np.column_stack([data[c] for c in _COLORS]).astype(np.float64)
        scan["rgb"] = np.clip(np.rint(rgb * (255.0 / top)), 0, 255).astype(np.uint8)
    if "intensity" in data:
        scan["intensity"] = np.asarray(data["intensity"], dtype=np.float32)
    return scan


def _color_maximum(header: pye57.ScanHeader) -> float:
    """The colour value that means full brightness (255 when the file does not say)."""
    try:
        limits = header["colorLimits"]
        top = max(float(limits[f"{c}Maximum"].value()) for c in _COLORS)
    except (*_E57_ERRORS, KeyError, AttributeError):
        return 255.0
    return top if top > 0 else 255.0  # a zero limit says nothing
