"""Write everything `hybrid label` produces for one input, all or nothing.

Files go to a hidden staging folder inside ``out_dir`` and are renamed into place only
when every one of them was written, so a failure leaves no partial outputs.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from hybrid.config import save_config
from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import write_cloud
from hybrid.fileio import write_json
from hybrid.pipeline.result import LabelingResult
from hybrid.report.colors import class_colors, error_colors, segment_colors
from hybrid.report.html import write_html
from hybrid.report.views import VIEWS, render, render_panels, structure_mask, write_png

#: Point-cloud formats `hybrid label --format` accepts.
CLOUD_FORMATS: tuple[str, ...] = ("ply", "npz", "las")


def output_stem(source: str | os.PathLike) -> str:
    """``room.ply`` -> ``room`` (the prefix of every output of that input)."""
    return Path(source).name.split(".")[0] or "cloud"


def write_outputs(out_dir: str | os.PathLike, cloud: LabeledCloud, result: LabelingResult, *,
                  source: str | os.PathLike | None = None, cloud_format: str = "ply",
                  png: bool = True, html: bool = False, report: dict | None = None
                  ) -> dict[str, Path]:
    """Write the labeled cloud, the JSON report, the config used, PNG views and (with
    ``html``) the HTML report for one input.

    The views colour by class and by segment; when ``cloud`` has ground-truth labels,
    a ``compare`` view per camera shows truth, prediction and the errors side by side,
    and the HTML report gains the truth and error colourings. The perspective views cut
    away the walls and ceiling nearest the camera (:mod:`hybrid.report.views`).

    Returns
    -------
    dict of str to Path
        What was written, by kind (``cloud``, ``report``, ``config``, ``png_*``, ``html``).
    """
    if cloud_format not in CLOUD_FORMATS:
        raise ValueError(f"unknown output format {cloud_format!r}; choose one of "
                         f"{', '.join(CLOUD_FORMATS)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = output_stem(source or cloud.name or "cloud")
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
    staging = Path(tempfile.mkdtemp(prefix=f".{stem}.", dir=out_dir))
    try:
        staged: dict[str, Path] = {}

        def stage(kind: str, name: str) -> Path:
            staged[kind] = staging / name
            return staged[kind]

        labeled = LabeledCloud(cloud.xyz, rgb=class_rgb, normals=cloud.normals,
                               labels=result.labels, name=cloud.name, taxonomy=result.taxonomy)
        extra = {"segment": result.segment_ids,
                 "confidence": result.point_probs.max(axis=1)}
        write_cloud(stage("cloud", f"{stem}.labeled.{cloud_format}"), labeled, extra=extra)
        report["outputs"] = {}
        save_config(result.config, stage("config", f"{stem}.config.yaml"))
        if png:
            for view in VIEWS:
                write_png(stage(f"png_{view}_class", f"{stem}.{view}.class.png"),
                          render(cloud.xyz, class_rgb, view, structure=structure))
                write_png(stage(f"png_{view}_segment", f"{stem}.{view}.segment.png"),
                          render(cloud.xyz, seg_rgb, view, structure=structure))
                if truth is not None:
                    write_png(stage(f"png_{view}_compare", f"{stem}.{view}.compare.png"),
                              render_panels(cloud.xyz, panels, view, structure=structure))
        if html:
            stage("html", f"{stem}.html")
        stage("report", f"{stem}.report.json")
        report["outputs"] = {kind: path.name for kind, path in staged.items()}
        if html:
            write_html(staged["html"], report, cloud.xyz, class_rgb, seg_rgb, cloud.rgb,
                       truth_rgb=truth_rgb, error_rgb=error_rgb, structure=structure)
        write_json(staged["report"], report)
        final = {}
        for kind, path in staged.items():
            final[kind] = out_dir / path.name
            os.replace(path, final[kind])
        return final
    finally:
        shutil.rmtree(staging, ignore_errors=True)
