"""Point-cloud files by extension: PLY, PCD, TXT/XYZ, NPY, NPZ, LAS/LAZ, E57 (read).

=========  ==========================================================================
.ply       ascii or binary (plyfile); vertex properties ``x y z red green blue nx ny nz
           label instance`` plus any extra scalar property (e.g. ``segment``)
.pcd       ascii, binary or binary_compressed (LZF); fields ``x y z rgb normal_x
           normal_y normal_z label instance`` plus extras; ``rgb``/``rgba`` packed as
           in PCL; NaN (invalid) points of organised scans are dropped
.txt .xyz  S3DIS rows ``x y z [r g b [label]]``, whitespace separated
.npy       an array of shape (N, 3), (N, 6) or (N, 7): ``x y z [r g b [label]]``
.npz       named arrays ``xyz rgb normals labels instances`` (per point), ``scene``
           and ``name`` (scalars) and any extra per-point array
.las .laz  laspy (LAZ through the lazrs backend); colours 16-bit, ``label``,
           ``instance``, ``nx ny nz`` and extras as extra-bytes dimensions
.e57       read only (pye57): all scans merged in their poses, colour, ``intensity``
=========  ==========================================================================

Each format lives in its own module of :mod:`hybrid.data.fileformats`, listed by
:mod:`hybrid.data.formats`; this module is the public entry point. Every reader
returns the same canonical fields (:data:`CANONICAL_FIELDS`); every writer goes through
:func:`hybrid.fileio.write_atomic`, and readers never modify their input. Missing,
unknown, corrupt or truncated files, and headers declaring more data than the file
holds, raise :class:`InputError` with one line that names the file and the problem,
before anything large is allocated.

Georeferenced coordinates (e.g. UTM, 1e7 m) stay exact: readers return float64 as
stored, :class:`LabeledCloud` moves them into a local frame (its ``origin``) before
they become float32, and writers add the origin back, in float64.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import laspy
import numpy as np
from lazrs import LazrsError
from plyfile import PlyParseError

from hybrid.data.cloud import LabeledCloud
from hybrid.data.fileformats.common import (
    CANONICAL_FIELDS,
    NAME_RE,
    RESERVED,
    Fields,
    drop_invalid_points,
    format_rows,
    log,
)
from hybrid.data.fileformats.ply import ply_vertex_fields
from hybrid.data.fileformats.table import TABLE_FIELDS
from hybrid.data.formats import FORMATS, SUPPORTED_EXTENSIONS, WRITABLE_EXTENSIONS, format_function
from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.errors import InputError
from hybrid.fileio import write_atomic

__all__ = ["CANONICAL_FIELDS", "SUPPORTED_EXTENSIONS", "WRITABLE_EXTENSIONS", "format_rows",
           "ply_vertex_fields", "read_cloud", "read_fields", "write_cloud"]

# library errors that mean "this file is corrupt or truncated"
_READ_ERRORS = (ValueError, KeyError, IndexError, EOFError, OSError, zipfile.BadZipFile,
                PlyParseError, laspy.LaspyException, LazrsError)
_TABLE_EXTENSIONS = (".txt", ".xyz", ".npy")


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
        are (N, count)). Values are as stored (coordinates in their file precision, e.g.
        float64): NaN coordinates are neither checked nor dropped here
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
        ``.ply``, ``.pcd``, ``.txt``/``.xyz``, ``.npy``, ``.npz``, ``.las``/``.laz``,
        ``.e57``.
    taxonomy : Taxonomy, default=DEFAULT_TAXONOMY
        The label space that stored labels index.

    Returns
    -------
    LabeledCloud
        Named after the file stem; the scene comes from ``.npz`` files only (else -1).
        Coordinates far from zero get a local frame (``origin``). Extra fields are not
        part of the cloud: use :func:`read_fields` for them. The invalid (NaN) points
        of PCD and E57 scans are dropped with a warning that gives their count.

    Raises
    ------
    InputError
        As :func:`read_fields`, and for empty clouds or NaN/inf coordinates (other
        formats); the message starts with the file name. Integer labels outside the
        taxonomy's range (another label space) are left out with a warning.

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
    if "invalid_nan" in meta:
        fields = drop_invalid_points(fields, path, meta["invalid_nan"])
    try:
        return LabeledCloud(
            xyz=fields["xyz"], rgb=fields.get("rgb"), normals=fields.get("normals"),
            labels=_taxonomy_labels(fields.get("labels"), taxonomy, path), instances=fields.get("instances"),
            scene=meta.get("scene", -1), name=meta.get("name", path.stem), taxonomy=taxonomy,
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_cloud(
    path: str | os.PathLike,
    cloud: LabeledCloud,
    extra: Mapping[str, np.ndarray] | None = None,
    binary: bool = True,
    compress: bool = False,
    template: str | os.PathLike | None = None,
) -> Path:
    """Write a cloud (and extra per-point fields) atomically; the format follows the extension.

    Parameters
    ----------
    path : path
        Target file; its extension picks the format (:data:`WRITABLE_EXTENSIONS`).
    cloud : LabeledCloud
        xyz, and rgb, normals, labels, instances when present.
    extra : mapping of str to ndarray of shape (n_points,), optional
        More per-point int/float fields, e.g. ``{"segment": ids}``; names must be
        identifiers and must not clash with the canonical column names.
    binary : bool, default=True
        PLY and PCD only: binary (little-endian) or ascii. TXT/XYZ are always text;
        NPY/NPZ/LAS/LAZ always binary. Ascii floats have 6 decimals.
    compress : bool, default=False
        PCD only: ``DATA binary_compressed`` (LZF, as PCL writes it).
    template : path, optional
        LAS/LAZ only: a LAS/LAZ file (typically the input) whose scale and offset the
        output keeps, so its integer coordinates equal the template's; ignored for other
        targets or templates, and when the cloud lies beyond the template's units.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    TXT/XYZ and NPY hold ``x y z [r g b [label]]`` only (black colours are written when
    a labeled cloud has none); fields they cannot hold are reported with a warning. PLY,
    PCD and LAS store integers as int32 (an extra field outside that range raises).
    Coordinates are written in world units: float32 for a cloud without an ``origin``,
    float64 (``origin + xyz``; PLY ``double``) for one with: within float32 rounding of
    the local coordinates (under 1 micrometre in a 16 m room). LAS coordinates are
    quantised to 10 micrometres, or to the ``template``'s units.

    Raises
    ------
    InputError
        Unknown or read-only extension, a non-LabeledCloud, or a bad ``extra`` field.
    """
    path = Path(path)
    ext = _extension(path)
    if FORMATS[ext][2] is None:
        raise InputError(f"{path}: {ext} files are read only; write one of "
                         f"{', '.join(WRITABLE_EXTENSIONS)}")
    writer = format_function(ext, write=True)
    if not isinstance(cloud, LabeledCloud):
        raise InputError(f"write_cloud needs a LabeledCloud, got {type(cloud).__name__}")
    fields = {k: getattr(cloud, k) for k in CANONICAL_FIELDS if getattr(cloud, k) is not None}
    fields["xyz"] = cloud.world_xyz() if cloud.has_origin else cloud.xyz
    fields.update(_check_extra(extra, len(cloud)))
    if ext in _TABLE_EXTENSIONS:
        dropped = [k for k in fields if k not in TABLE_FIELDS]
        if dropped:
            log.warning("%s: the %s format holds x y z [r g b [label]] only; not written: %s",
                        path, path.suffix, ", ".join(dropped))
            fields = {k: v for k, v in fields.items() if k in TABLE_FIELDS}
    if compress and ext != ".pcd":
        raise InputError(f"{path}: compress applies to .pcd only (use .laz for compressed LAS)")
    options: dict = {"compress": True} if compress else {}
    if template is not None and ext in (".las", ".laz"):
        options["template"] = Path(template)
    write_atomic(path, lambda tmp: writer(tmp, fields, cloud, binary, **options))
    log.debug("wrote %s (%d points, fields %s)", path, len(cloud), ", ".join(fields))
    return path


# --- dispatch and validation -----------------------------------------------------------


def _extension(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise InputError(f"unsupported point-cloud extension {path.suffix or '(none)'!r} "
                         f"for {path}; supported: {', '.join(SUPPORTED_EXTENSIONS)}")
    return ext


def _read(path: Path) -> tuple[Fields, dict]:
    reader = format_function(_extension(path))
    if path.is_dir():
        raise InputError(f"{path} is a folder, not a point-cloud file")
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


def _taxonomy_labels(labels: np.ndarray | None, taxonomy: Taxonomy, path: Path
                     ) -> np.ndarray | None:
    """The file's labels, or None when they are numbers of another label space (e.g. a
    PCL ``label`` field of segment ids): such a cloud is read without labels, with a
    warning, rather than refused."""
    if labels is None or labels.dtype.kind not in "iu" or not labels.size:
        return labels
    low, high = labels.min(), labels.max()
    if low >= -1 and high < taxonomy.n_classes:
        return labels
    log.warning("%s: the label field holds [%d, %d], outside the taxonomy's classes "
                "[-1, %d]; read without labels (read_fields gives the field)", path, low,
                high, taxonomy.n_classes - 1)
    return None


def _check_extra(extra: Mapping[str, np.ndarray] | None, n: int) -> Fields:
    if extra is None:
        return {}
    if not isinstance(extra, Mapping):
        raise InputError(f"extra must be a mapping name -> array, got {type(extra).__name__}")
    out = {}
    for name, values in extra.items():
        if not isinstance(name, str) or not NAME_RE.match(name) or name in RESERVED:
            raise InputError(f"extra field name {name!r} is invalid: use an identifier that "
                             f"is not one of {', '.join(sorted(RESERVED))}")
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
