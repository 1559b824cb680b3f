"""Study tables from the cells' saved predictions, written as JSON and Markdown.

Every measured figure is recomputed from a cell's prediction file (see
:mod:`hybrid.studies.runner`) with :func:`hybrid.metrics.confusion_matrix` and
:func:`hybrid.metrics.segmentation_scores`, in percent like the paper's figure printed
beside it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hybrid.data.taxonomy import Taxonomy
from hybrid.errors import InputError
from hybrid.fileio import write_atomic, write_json
from hybrid.metrics import confusion_matrix, segmentation_scores
from hybrid.studies.catalog import Row, Study

#: Column headers of the summary metrics (the paper's names).
HEADERS: dict[str, str] = {"oacc": "oAcc", "macc": "Acc", "miou": "mIoU",
                           "micro_f": "micro F", "macro_f": "macro F"}


def row_scores(truth: np.ndarray, pred: np.ndarray, names: tuple[str, ...],
               metrics: tuple[str, ...], per_class: bool) -> dict:
    """Measured figures of one row, in percent.

    Parameters
    ----------
    truth, pred : ndarray of shape (n,), int
        True and predicted indices (-1 in ``truth``: unlabelled, left out).
    names : tuple of str
        Class (or scene) names; their number is the confusion matrix's size.
    metrics : tuple of str
        Summary scores to report (fields of :class:`hybrid.metrics.SegmentationScores`).
    per_class : bool
        Also ``acc``: the accuracy (recall) of every class present in the truth.

    Returns
    -------
    dict
        ``{metric: percent, ..., "acc": {name: percent}, "confusion": [[...]]}``.
    """
    confusion = confusion_matrix(truth, pred, len(names), ignore_index=-1)
    scores = segmentation_scores(confusion, names)
    out: dict = {m: 100.0 * float(getattr(scores, m)) for m in metrics}
    if per_class:
        out["acc"] = {name: 100.0 * float(a) for name, a, n in
                      zip(names, scores.acc, scores.support, strict=True) if n > 0}
    out["confusion"] = confusion.tolist()
    return out


def build_table(study: Study, cell_dirs: dict[str, Path], out_dir: str | os.PathLike,
                meta: dict, taxonomy: Taxonomy) -> dict:
    """The table of ``study`` from its cells' prediction files.

    Parameters
    ----------
    study : Study
    cell_dirs : dict of str to Path
        The cell folder of every row, by row label.
    out_dir : path-like
        The study output folder (rows record their files relative to it).
    meta : dict
        ``budget``, ``data`` and ``commit``, copied into the table.
    taxonomy : Taxonomy
        Label space of the predictions.

    Returns
    -------
    dict
        ``study``, ``title``, ``source``, ``task``, ``metrics``, ``note``, the ``meta``
        keys and ``rows``: per row its ``label``, ``cell``, ``predictions`` (file),
        ``key``, ``measured`` (:func:`row_scores`), ``paper`` (or None) and ``n``
        (scored rooms or points).

    Raises
    ------
    InputError
        A prediction file or array is missing (the cell was not evaluated).
    """
    names = taxonomy.scenes if study.task == "scene" else taxonomy.classes
    rows = []
    for row in study.rows:
        path = cell_dirs[row.label] / f"predictions_{row.evaluation}.npz"
        truth, pred = _arrays(path, study.task, row)
        rows.append({
            "label": row.label, "cell": cell_dirs[row.label].name,
            "predictions": str(path.relative_to(out_dir)), "key": row.key,
            "measured": row_scores(truth, pred, names, study.metrics, study.per_class),
            "paper": None if row.paper is None else dict(row.paper),
            "n": int((truth >= 0).sum())})
    return {"study": study.name, "title": study.title, "source": study.source,
            "task": study.task, "metrics": list(study.metrics), "per_class": study.per_class,
            "classes": list(names), "note": study.note, **meta, "rows": rows}


def to_markdown(table: dict) -> str:
    """The table as Markdown: ``measured (paper)`` in every cell, percent."""
    per_class = [n for n in table["classes"]
                 if table["per_class"] and any(n in r["measured"].get("acc", {})
                                               for r in table["rows"])]
    headers = ["", *(HEADERS.get(m, m) for m in table["metrics"]), *per_class]
    lines = [f"# {table['title']}", "",
             f"{table['source']}: measured (paper), in percent. Budget: "
             + ", ".join(f"{k} {v}" for k, v in table["budget"].items())
             + f". Data: {_data_text(table['data'])}. Code: {table['commit']}.", "",
             "| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in table["rows"]:
        paper = row["paper"] or {}
        cells = [_pair(row["measured"][m], paper.get(m)) for m in table["metrics"]]
        cells += [_pair(row["measured"].get("acc", {}).get(n), paper.get("acc", {}).get(n))
                  for n in per_class]
        lines.append("| " + " | ".join([row["label"], *cells]) + " |")
    unit = "test rooms" if table["task"] == "scene" else "test points"
    lines += ["", f"Scored on {table['rows'][0]['n']:,} {unit}; Acc is the mean per-class "
              "accuracy, a scene column its accuracy (recall); — : no figure."]
    if table["note"]:
        lines += ["", table["note"]]
    return "\n".join(lines) + "\n"


def write_table(table: dict, stem: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``<stem>.json`` and ``<stem>.md`` atomically; returns both paths."""
    stem = Path(stem)
    json_path = write_json(stem.with_suffix(".json"), table)
    text = to_markdown(table)
    md_path = write_atomic(stem.with_suffix(".md"), lambda p: p.write_text(text))
    return json_path, md_path


def _arrays(path: Path, task: str, row: Row) -> tuple[np.ndarray, np.ndarray]:
    if not path.is_file():
        raise InputError(f"{path} is missing: the cell of row {row.label!r} was not evaluated")
    with np.load(path) as data:
        if row.key not in data:
            raise InputError(f"{path} has no {row.key!r} predictions (row {row.label!r}); "
                             f"it holds {', '.join(k for k in data if k != 'settings')}")
        return data[f"{task}_true"].astype(np.int64), data[row.key].astype(np.int64)


def _pair(measured: float | None, paper: float | None) -> str:
    text = "—" if measured is None or np.isnan(measured) else f"{measured:.1f}"
    return text if paper is None else f"{text} ({paper:.1f})"


def _data_text(data: dict) -> str:
    if "root" in data:
        return f"{data['root']} (content {data['content']})"
    return (f"synthetic ({data['generator']} v{data['version']}), {data['rooms_per_scene']} "
            f"rooms per scene of {data['points']:,} points, seed {data['seed']}")
