"""Evaluation on whole rooms: every point of every room of a split, with
:func:`hybrid.infer.predict` (votes), scored with :mod:`hybrid.metrics`.

Point-level segmentation scores pool the points of all rooms into one confusion matrix
(rows = truth; unlabelled points, -1, are left out); scene scores pool the rooms. The
definitions (oAcc, mAcc, IoU, mIoU over the classes present, ...) are those of
:func:`hybrid.metrics.segmentation_scores`.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from hybrid.data.cloud import LabeledCloud
from hybrid.engine import distributed as D
from hybrid.engine.checkpoint import load_checkpoint, model_from_checkpoint
from hybrid.engine.dataset import load_split
from hybrid.errors import InputError
from hybrid.fileio import write_json
from hybrid.metrics import confusion_matrix, segmentation_scores

logger = logging.getLogger(__name__)


def _numpy(a) -> np.ndarray:
    return a.detach().cpu().numpy() if isinstance(a, torch.Tensor) else np.asarray(a)


class ConfusionAccumulator:
    """Running confusion matrices of the segmentation (C×C) and scene (S×S) tasks.

    Parameters
    ----------
    n_classes, n_scenes : int

    Attributes
    ----------
    seg : ndarray of shape (n_classes, n_classes), int64
    scene : ndarray of shape (n_scenes, n_scenes), int64
        Rows are the truth, columns the prediction.
    """

    def __init__(self, n_classes: int, n_scenes: int) -> None:
        self.n_classes, self.n_scenes = n_classes, n_scenes
        self.seg = np.zeros((n_classes, n_classes), dtype=np.int64)
        self.scene = np.zeros((n_scenes, n_scenes), dtype=np.int64)
        self.has_seg = self.has_scene = False

    def add(self, *, seg_true=None, seg_probs=None, scene_true=None, scene_probs=None) -> None:
        """Add predictions (arrays or tensors): probabilities (..., K) and the true labels
        (...) with -1 for unlabelled; a pair left as None is skipped."""
        if seg_probs is not None:
            pred = _numpy(seg_probs.argmax(-1)).ravel()
            self.seg += confusion_matrix(_numpy(seg_true).ravel(), pred, self.n_classes,
                                         ignore_index=-1)
            self.has_seg = True
        if scene_probs is not None:
            pred = _numpy(scene_probs.argmax(-1)).ravel()
            self.scene += confusion_matrix(_numpy(scene_true).ravel(), pred, self.n_scenes,
                                           ignore_index=-1)
            self.has_scene = True

    def reduce(self, ctx: D.DistContext) -> None:
        """Sum the matrices over DDP ranks (no-op when not distributed)."""
        if not ctx.distributed:
            return
        flags = torch.tensor([self.has_seg, self.has_scene], dtype=torch.int64)
        both = torch.from_numpy(np.concatenate([self.seg.ravel(), self.scene.ravel()]))
        tensors = [t.to(ctx.device) for t in (flags, both)]
        for t in tensors:
            D.all_reduce_sum(t, ctx)
        flags, both = (t.cpu().numpy() for t in tensors)
        self.has_seg, self.has_scene = bool(flags[0]), bool(flags[1])
        self.seg = both[: self.seg.size].reshape(self.seg.shape)
        self.scene = both[self.seg.size:].reshape(self.scene.shape)

    def scores(self, class_names=None, scene_names=None) -> dict:
        """``{"seg": SegmentationScores, "scene": SegmentationScores}`` (see
        :func:`hybrid.metrics.segmentation_scores`) for the tasks that received
        predictions; the names label the per-class values."""
        out = {}
        if self.has_seg:
            out["seg"] = segmentation_scores(self.seg, class_names)
        if self.has_scene:
            out["scene"] = segmentation_scores(self.scene, scene_names)
        return out

    def summary(self) -> dict:
        """``{task}_oacc`` and ``{task}_miou`` as floats, for the tasks present."""
        return {f"{task}_{key}": float(getattr(s, key)) for task, s in self.scores().items()
                for key in ("oacc", "miou")}


def confusion_percent(confusion: np.ndarray) -> np.ndarray:
    """Row-normalised confusion matrix in percent: ``100 * M[i, j] / sum_j M[i, j]``.

    Parameters
    ----------
    confusion : array-like of shape (C, C), int
        Rows = truth, columns = prediction.

    Returns
    -------
    ndarray of shape (C, C), float64
        Each row with points sums to 100; a row without points (class absent from the
        truth) is all 0.

    Examples
    --------
    >>> confusion_percent([[3, 1], [0, 0]]).tolist()
    [[75.0, 25.0], [0.0, 0.0]]
    """
    m = np.asarray(confusion, dtype=np.float64)
    rows = m.sum(axis=1, keepdims=True)
    return np.divide(100 * m, rows, out=np.zeros_like(m), where=rows > 0)


def evaluate(model: torch.nn.Module, rooms: Sequence[LabeledCloud], *, votes: int = 3,
             n_points: int = 4096, batch_size: int = 8, device: str | torch.device | None = None,
             seed: int = 0, max_points: int | None = None,
             matmul_precision: str = "highest") -> dict:
    """Score ``model`` on whole labelled rooms.

    Parameters
    ----------
    model : torch.nn.Module
        E.g. from :func:`hybrid.engine.checkpoint.load_model`.
    rooms : sequence of LabeledCloud
        With ``labels`` (and ``scene`` for the scene scores; -1 rooms are not scored).
    votes, n_points, batch_size, device, seed, max_points, matmul_precision
        Passed to :func:`hybrid.infer.predict`.

    Returns
    -------
    dict
        ``seg`` and/or ``scene``: the :func:`~hybrid.metrics.segmentation_scores` of the
        pooled confusion matrices (``to_dict()``: oacc, macc, miou, per-class iou, ...)
        the ``confusion`` matrix (counts, rows = truth) and ``confusion_percent`` (each
        row as a percentage of the true class's points); ``rooms``: per room name, true and predicted scene, scene
        probabilities and point accuracy; ``settings``: the inference parameters;
        ``points``, ``seconds``.

    Raises
    ------
    InputError
        No rooms, or a room without labels.
    """
    from hybrid.infer import predict

    rooms = list(rooms)
    if not rooms:
        raise InputError("no rooms to evaluate; check the data folder and split")
    unlabelled = [r.name for r in rooms if r.labels is None]
    if unlabelled:
        raise InputError(f"rooms without point labels cannot be scored: {unlabelled[:5]}")
    taxonomy = getattr(model, "taxonomy", None) or rooms[0].taxonomy
    acc = ConfusionAccumulator(taxonomy.n_classes, taxonomy.n_scenes)
    per_room = []
    tic = time.perf_counter()
    for room in tqdm(rooms, desc="evaluate", unit="room", leave=False):
        pred = predict(model, room, votes=votes, n_points=n_points, batch_size=batch_size,
                       device=device, seed=seed, max_points=max_points,
                       matmul_precision=matmul_precision)
        scene = np.array([room.scene])
        acc.add(seg_true=room.labels, seg_probs=pred.point_probs, scene_true=scene,
                scene_probs=None if pred.scene_probs is None else pred.scene_probs[None])
        entry = {"name": room.name, "scene": room.scene_name, "pred_scene": pred.scene_name}
        if pred.scene_probs is not None:
            entry["scene_probs"] = dict(zip(taxonomy.scenes, pred.scene_probs.tolist(),
                                            strict=True))
        if pred.point_probs is not None:
            labelled = room.labels >= 0
            hits = pred.labels[labelled] == room.labels[labelled]
            entry["seg_oacc"] = float(hits.mean()) if hits.size else None
        per_room.append(entry)
    report = {}
    for task, scores in acc.scores(taxonomy.classes, taxonomy.scenes).items():
        confusion = acc.seg if task == "seg" else acc.scene
        report[task] = {**scores.to_dict(), "confusion": confusion.tolist(),
                        "confusion_percent": confusion_percent(confusion).tolist()}
    report.update(rooms=per_room, points=int(sum(len(r) for r in rooms)),
                  seconds=time.perf_counter() - tic,
                  settings={"votes": votes, "n_points": n_points, "seed": seed,
                            "max_points": max_points, "matmul_precision": matmul_precision})
    return report


def evaluate_checkpoint(checkpoint: str | os.PathLike, data_root: str | os.PathLike,
                        split: str = "test", *, out: str | os.PathLike | None = None,
                        device: str | torch.device | None = None,
                        cache_dir: str | os.PathLike | None = None,
                        data_format: str = "auto", **params) -> dict:
    """Load a checkpoint, score it on a split of ``data_root`` and write the report as
    JSON to ``out`` when given.

    ``n_points`` defaults to the checkpoint's training sample size; other ``params``
    go to :func:`evaluate`; ``cache_dir`` caches parsed rooms and ``data_format`` names
    the layout of ``data_root`` (S3DIS, ScanNet, ...; "auto" detects it; see
    :func:`hybrid.engine.dataset.load_split`).

    Raises
    ------
    CheckpointError
        Unusable checkpoint, or one whose taxonomy differs from the data's.
    InputError
        An empty split.
    """
    rooms = load_split(data_root, split, cache_dir, data_format)
    ckpt = load_checkpoint(checkpoint, taxonomy=rooms[0].taxonomy)
    model = model_from_checkpoint(ckpt, device=D.resolve_device(device))
    params.setdefault("n_points", (ckpt.train_config or {}).get("n_points", 4096))
    report = evaluate(model, rooms, **params)
    report.update(checkpoint=str(Path(checkpoint)), split=split, data=str(data_root),
                  checkpoint_epoch=ckpt.epoch)
    if out is not None:
        write_json(out, report)
    return report
