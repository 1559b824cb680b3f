"""Self-contained HTML report: an interactive 3D view (software renderer on a canvas, no
external scripts, opens offline), the per-class table, the scene decision with the rules
that fired, accuracy against ground truth when present, MRF energies and timings.

When the cloud has ground truth, a second view shows the truth beside the prediction
(one camera drives both) and an "errors" colouring marks the wrongly labelled points.
The cut-away drops the ceiling and, like the PNG views, the wall and ceiling points on
the camera's side of the room centre (recomputed as the view turns)."""

from __future__ import annotations

import base64
import json
import re
from importlib import resources
from pathlib import Path

import numpy as np

from hybrid.fileio import write_atomic

#: Points embedded in the page; more makes the file large and the view slow.
MAX_POINTS = 150_000


#: The truth view and the errors button, present only when the cloud has ground truth.
_TRUTH_VIEW = ('<div class="pane"><div class="muted">ground truth</div>'
               '<canvas id="view-truth" width="900" height="560"></canvas></div>')
_ERROR_BUTTON = '<button id="by-error">errors</button>'


def render_html(report: dict, xyz: np.ndarray, class_rgb: np.ndarray, segment_rgb: np.ndarray,
                input_rgb: np.ndarray | None = None, max_points: int = MAX_POINTS,
                seed: int = 0, *, truth_rgb: np.ndarray | None = None,
                error_rgb: np.ndarray | None = None,
                structure: np.ndarray | None = None) -> str:
    """The report page as a string.

    Parameters
    ----------
    report : dict
        The JSON report of :class:`hybrid.pipeline.LabelingResult` (``to_report()``).
    xyz : ndarray of shape (n_points, 3), float32, metres
    class_rgb, segment_rgb, input_rgb : ndarray of shape (n_points, 3), uint8
        Colours for the three colouring modes; ``input_rgb`` None shows grey.
    max_points : int, default=150000
        A seeded random subset of this size is embedded when the cloud is larger.
    seed : int, default=0
        Seed of that subset.
    truth_rgb, error_rgb : ndarray of shape (n_points, 3), uint8, optional
        Colours of the true classes and of the errors
        (:func:`hybrid.report.colors.error_colors`); given together, they add the truth
        view and the errors colouring.
    structure : ndarray of shape (n_points,), bool, optional
        Points the cut-away drops on the camera's side of the room centre
        (:func:`hybrid.report.views.structure_mask`); None drops only the ceiling.

    Raises
    ------
    ValueError
        If only one of ``truth_rgb`` and ``error_rgb`` is given.
    """
    if (truth_rgb is None) != (error_rgb is None):
        raise ValueError("truth_rgb and error_rgb go together: give both or neither")
    n = len(xyz)
    keep = np.arange(n)
    if n > max_points:
        keep = np.sort(np.random.default_rng(seed).choice(n, max_points, replace=False))
    pts = np.asarray(xyz, dtype=np.float64)[keep]
    lo = pts.min(axis=0)
    span = np.maximum(pts.max(axis=0) - lo, 1e-9)
    quantised = np.rint((pts - lo) / span * 65535).astype("<u2")
    if input_rgb is None:
        input_rgb = np.full((n, 3), 160, dtype=np.uint8)
    if structure is None:
        structure = np.zeros(n, dtype=bool)

    def b64(a: np.ndarray) -> str:
        return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")

    cloud = {"xyz": b64(quantised), "lo": lo.tolist(), "span": span.tolist(),
             "class_rgb": b64(class_rgb[keep].astype(np.uint8)),
             "segment_rgb": b64(segment_rgb[keep].astype(np.uint8)),
             "input_rgb": b64(input_rgb[keep].astype(np.uint8)),
             "structure": b64(np.asarray(structure, bool)[keep].astype(np.uint8))}
    truth = truth_rgb is not None
    if truth:
        cloud["truth_rgb"] = b64(truth_rgb[keep].astype(np.uint8))
        cloud["error_rgb"] = b64(error_rgb[keep].astype(np.uint8))
    template = resources.files("hybrid.report").joinpath("template.html").read_text()
    name = report.get("input", {}).get("name", "cloud")
    scene = report.get("scene", {})
    values = {
        "title": _escape(f"{name}: {(scene or {}).get('corrected', 'no scene')}"),
        "subtitle": _escape(f"{report['input']['points']} points, mode {report['config']['mode']}"),
        "shown": str(len(keep)), "total": str(n),
        "report_json": _script_json(report), "cloud_json": _script_json(cloud),
        "truth_view": _TRUTH_VIEW if truth else "", "error_button": _ERROR_BUTTON if truth else "",
    }
    # {{name}} markers, not string.Template: the page's JavaScript uses ${...} itself
    return re.sub(r"\{\{(\w+)\}\}", lambda m: values[m.group(1)], template)


def write_html(path: str | Path, *args, **kwargs) -> Path:
    """Render with :func:`render_html` and write atomically."""
    page = render_html(*args, **kwargs)
    return write_atomic(path, lambda p: p.write_text(page, encoding="utf-8"))


def _script_json(data: dict) -> str:
    # inside <script>, "</" would end the element early
    return json.dumps(data, default=lambda v: v.tolist()).replace("</", "<\\/")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
