"""Write everything `hybrid label` produces for one input, all or nothing.

Files go to a hidden staging folder inside ``out_dir`` and are renamed into place only
when every one of them was written, so a failure leaves no partial outputs. The staging
folder carries the writing process's id: one left by a run that was killed is removed
by the next run into the same folder.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the writers load the plotting stack; naming outputs must not
    from hybrid.data.cloud import LabeledCloud
    from hybrid.pipeline.result import LabelingResult

#: Point-cloud formats `hybrid label --format` accepts.
CLOUD_FORMATS: tuple[str, ...] = ("ply", "npz", "las")
#: Name of a labeled cloud written here: never read back as an input of a folder.
LABELED_CLOUD_RE = re.compile(r"\.labeled\.(?:" + "|".join(CLOUD_FORMATS) + r")$",
                              re.IGNORECASE)
_STAGING_RE = re.compile(r"^\..+\.staging-(\d+)-")


def output_stem(source: str | os.PathLike) -> str:
    """``room.ply`` -> ``room`` (the prefix of every output of that input)."""
    return Path(source).name.split(".")[0] or "cloud"


def output_names(stem: str, cloud_format: str = "ply", png: bool = True,
                 html: bool = False, truth: bool = True) -> list[str]:
    """The file names :func:`write_outputs` writes for one input (with ``truth``, the
    comparison views of an input with labels too), without writing."""
    from hybrid.report.views import VIEWS

    names = [f"{stem}.labeled.{cloud_format}", f"{stem}.config.yaml", f"{stem}.report.json"]
    if png:
        kinds = ("class", "segment", "compare") if truth else ("class", "segment")
        names += [f"{stem}.{view}.{kind}.png" for view in VIEWS for kind in kinds]
    return names + ([f"{stem}.html"] if html else [])


def unique_stems(sources: Sequence[str | os.PathLike]) -> list[str]:
    """One output stem per input, distinct: the first input of a stem keeps it, later
    ones get ``-2``, ``-3``, ... (``a/room.ply b/room.ply`` -> ``room``, ``room-2``)."""
    stems = [output_stem(s) for s in sources]
    natural = set(stems)
    used: set[str] = set()
    unique = []
    for stem in stems:
        name, k = stem, 1
        # a numbered name must not be taken, nor be another input's own stem
        while name in used or (name != stem and name in natural):
            k += 1
            name = f"{stem}-{k}"
        used.add(name)
        unique.append(name)
    return unique


def is_labeled_output(path: str | os.PathLike) -> bool:
    """Whether ``path`` is named like a labeled cloud that `hybrid label` writes."""
    return bool(LABELED_CLOUD_RE.search(Path(path).name))


def remove_stale_staging(out_dir: str | os.PathLike) -> list[Path]:
    """Remove the staging folders in ``out_dir`` of processes that no longer run (a run
    killed while writing); returns them."""
    removed = []
    for entry in Path(out_dir).glob(".*.staging-*"):
        match = _STAGING_RE.match(entry.name)
        if entry.is_dir() and match and not _alive(int(match.group(1))):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def write_outputs(out_dir: str | os.PathLike, cloud: LabeledCloud, result: LabelingResult, *,
                  source: str | os.PathLike | None = None, cloud_format: str = "ply",
                  png: bool = True, html: bool = False, report: dict | None = None,
                  stem: str | None = None) -> dict[str, Path]:
    """Write the labeled cloud, the JSON report, the config used, PNG views and (with
    ``html``) the HTML report for one input.

    The views colour by class and by segment; when ``cloud`` has ground-truth labels,
    a ``compare`` view per camera shows truth, prediction and the errors side by side,
    and the HTML report gains the truth and error colourings. The perspective views cut
    away the walls and ceiling nearest the camera (:mod:`hybrid.report.views`).

    Parameters
    ----------
    stem : str, optional
        Prefix of every output; default :func:`output_stem` of ``source`` (or of the
        cloud's name). Batches pass :func:`unique_stems` so inputs of one name do not
        overwrite each other.

    The report's ``timings`` gain ``write``: seconds spent writing the other outputs
    (the report itself is written last).

    Returns
    -------
    dict of str to Path
        What was written, by kind (``cloud``, ``report``, ``config``, ``png_*``, ``html``).
    """
    from hybrid.config import save_config
    from hybrid.data.cloud import LabeledCloud
    from hybrid.data.io import write_cloud
    from hybrid.fileio import write_json
    from hybrid.report.colors import class_colors, error_colors, segment_colors
    from hybrid.report.html import write_html
    from hybrid.report.views import VIEWS, paint, project, render_panels, structure_mask, write_png

    clock = time.perf_counter()
    if cloud_format not in CLOUD_FORMATS:
        raise ValueError(f"unknown output format {cloud_format!r}; choose one of "
                         f"{', '.join(CLOUD_FORMATS)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_stale_staging(out_dir)
    stem = stem or output_stem(source or cloud.name or "cloud")
    report = report if report is not None else result.to_report(
        cloud, None if source is None else os.fspath(source))
    class_rgb = class_colors(result.labels, result.taxonomy)
    seg_rgb = segment_colors(result.segment_ids)
    truth = cloud.labels if cloud.has_labels else None
    structure = structure_mask(result.taxonomy, result.labels, truth)
    truth_rgb = error_rgb = None
    if truth is not None:
        truth_rgb = class_colors(truth, result.taxonomy)
        error_rgb = error_colors(result.labels, truth)
        labelled = truth >= 0
        wrong = int((result.labels[labelled] != truth[labelled]).sum())
        panels = [("truth", truth_rgb), ("prediction", class_rgb),
                  (f"errors: {wrong} of {int(labelled.sum())} points", error_rgb)]
    staging = Path(tempfile.mkdtemp(prefix=f".{stem}.staging-{os.getpid()}-", dir=out_dir))
    try:
        staged: dict[str, Path] = {}

        def stage(kind: str, name: str) -> Path:
            staged[kind] = staging / name
            return staged[kind]

        labeled = LabeledCloud(cloud.xyz, rgb=class_rgb, normals=cloud.normals,
                               labels=result.labels, name=cloud.name, taxonomy=result.taxonomy,
                               origin=cloud.origin)
        extra = {"segment": result.segment_ids,
                 "confidence": result.point_probs.max(axis=1)}
        # a LAS input's scale and offset carry over to a LAS output
        write_cloud(stage("cloud", f"{stem}.labeled.{cloud_format}"), labeled, extra=extra,
                    template=source)
        report["outputs"] = {}
        save_config(result.config, stage("config", f"{stem}.config.yaml"))
        if png:
            for view in VIEWS:
                # one projection per camera serves every colouring of it
                winner = project(cloud.xyz, view, structure=structure)
                write_png(stage(f"png_{view}_class", f"{stem}.{view}.class.png"),
                          paint(winner, class_rgb))
                write_png(stage(f"png_{view}_segment", f"{stem}.{view}.segment.png"),
                          paint(winner, seg_rgb))
                if truth is not None:
                    write_png(stage(f"png_{view}_compare", f"{stem}.{view}.compare.png"),
                              render_panels(cloud.xyz, panels, view, structure=structure,
                                            winner=winner))
        if html:
            stage("html", f"{stem}.html")
        stage("report", f"{stem}.report.json")
        report["outputs"] = {kind: path.name for kind, path in staged.items()}
        if html:
            write_html(staged["html"], report, cloud.xyz, class_rgb, seg_rgb, cloud.rgb,
                       truth_rgb=truth_rgb, error_rgb=error_rgb, structure=structure)
        report.setdefault("timings", {})["write"] = time.perf_counter() - clock
        write_json(staged["report"], report)
        final = {}
        for kind, path in staged.items():
            final[kind] = out_dir / path.name
            os.replace(path, final[kind])
        return final
    finally:
        shutil.rmtree(staging, ignore_errors=True)
