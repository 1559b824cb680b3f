"""Inference: per-point class probabilities and scene probabilities of a whole cloud.

:func:`predict` runs a model on samples of the cloud:

1. The cloud becomes network input with the model's :class:`~hybrid.engine.features.InputSpec`
   (room-normalised xyz and features, exactly as in training, no augmentation;
   :func:`hybrid.engine.features.room_features`).
2. *Anchor* points: every point (default), or ``max_points`` of them drawn at random
   when ``max_points`` is given and the cloud is larger.
3. Samples, as the model was trained (``input_spec.sampling``):

   ``"room"``
       each vote is a random partition of the anchors into chunks of ``n_points`` (the
       last chunk is filled up with random anchors; a cloud smaller than ``n_points``
       is one chunk of all its points plus random repeats, as in training). Every
       chunk is a whole-scene sample, so every anchor is predicted at least once per
       vote; class and scene probabilities come from every chunk.
   ``"two_scale"``
       segmentation on an overlapping sliding grid of columns (side
       ``input_spec.column_size``, centres ``stride`` apart, default half a column,
       covering the room's box: :func:`hybrid.engine.columns.column_chunks`): each
       vote cuts every column into chunks of ``n_points`` of its anchors, x, y centred
       on the column, so every anchor is predicted in every column that holds it, once
       per vote. The scene from ``scene_samples`` whole-room samples of ``n_points``
       anchors. At the default stride every point lies in about four columns, so one
       vote already averages four predictions: a 200k-point office (8.7 x 4.7 m) with
       60k anchors takes 54 column samples per vote against 15 whole-room ones, and
       ``votes=1`` costs about what three whole-room votes do.

4. Samples go through the model in batches of ``batch_size``; per-point softmax
   probabilities are averaged over every occurrence of the point, scene probabilities
   (``softmax(scene_logits)``, or for point-based models the mean per-point
   ``softmax(point_scene_logits)``) over the scene samples.
5. Points that are not anchors get the 3-NN inverse-distance interpolation
   ``Σ_k w_k p_k / Σ_k w_k``, ``w_k = 1 / max(d_k, 1e-8)``, of the anchors'
   probabilities (a ``pykdtree`` KD-tree), as PointNet++'s feature propagation does.

The result is deterministic for a given ``seed`` and runs on CPU or CUDA.
"""

from __future__ import annotations

import logging
import numbers
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import torch
from pykdtree.kdtree import KDTree

from hybrid.config import check_number
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import Taxonomy
from hybrid.engine import precision
from hybrid.engine.columns import column_chunks, partition, sample_indices
from hybrid.engine.features import InputSpec, room_features
from hybrid.engine.outputs import scene_probabilities
from hybrid.errors import CheckpointError, InputError

__all__ = ["Prediction", "demo_model_path", "load_demo_model", "predict",
           "scene_probabilities"]

logger = logging.getLogger(__name__)


@dataclass
class Prediction:
    """What :func:`predict` returns.

    Attributes
    ----------
    point_probs : ndarray of shape (n_points, n_classes), float32, or None
        Class probabilities of every point (rows sum to 1); None when the model's
        segmentation task is off.
    scene_probs : ndarray of shape (n_scenes,), float32, or None
        Scene probabilities (sum to 1); None when the scene task is off.
    taxonomy : Taxonomy
        Label space of the indices.
    n_samples : int
        Forward samples run (chunks over all votes, and scene samples).
    """

    point_probs: np.ndarray | None
    scene_probs: np.ndarray | None
    taxonomy: Taxonomy
    n_samples: int

    @property
    def labels(self) -> np.ndarray | None:
        """Most probable class per point, shape (n_points,), int64."""
        return None if self.point_probs is None else self.point_probs.argmax(axis=1)

    @property
    def scene(self) -> int:
        """Most probable scene index (-1 when the scene task is off)."""
        return -1 if self.scene_probs is None else int(self.scene_probs.argmax())

    @property
    def scene_name(self) -> str | None:
        return self.taxonomy.scenes[self.scene] if self.scene >= 0 else None


def predict(model: torch.nn.Module, cloud: LabeledCloud, votes: int = 3, n_points: int = 4096,
            batch_size: int = 8, device: str | torch.device | None = None, seed: int = 0, *,
            max_points: int | None = None, input_spec: InputSpec | None = None,
            matmul_precision: str = "highest", stride: float | None = None,
            scene_samples: int = 8) -> Prediction:
    """Predict class probabilities for every point of ``cloud`` and its scene probabilities.

    Parameters
    ----------
    model : torch.nn.Module
        A registry model (``model(points)`` returns a dict of logits), e.g. from
        :func:`hybrid.engine.checkpoint.load_model`.
    cloud : LabeledCloud
        Any number of points (also fewer than ``n_points``).
    votes : int, default=3
        Random partitions of the cloud (or of every column), each predicted completely.
    n_points : int, default=4096
        Points per forward sample (the training sample size).
    batch_size : int, default=8
        Samples per forward pass.
    device : str or torch.device, optional
        Default: the device of the model's parameters; otherwise the model is moved there.
    seed : int, default=0
    max_points : int, optional
        Predict at most this many anchor points and interpolate the rest (module
        docstring); default: predict every point.
    input_spec : InputSpec, optional
        Default: ``model.input_spec`` (set by ``load_model``), else ``InputSpec()``.
    matmul_precision : {"highest", "high", "medium"}, default="highest"
        Float32 matrix-product precision of the forward passes
        (:mod:`hybrid.engine.precision`; ``"medium"``: bfloat16 products on AMX CPUs).
    stride : float, optional
        Metres between the centres of the sliding grid's columns (``two_scale`` models;
        at most the column size); default: half the column size, so every point lies in
        about four columns.
    scene_samples : int, default=8
        Whole-room samples the scene is averaged over (``two_scale`` models).

    Returns
    -------
    Prediction

    Raises
    ------
    InputError
        A non-cloud input, missing colours the model needs, or input channels that do
        not match the model.
    ValueError
        A count (``votes``, ``n_points``, ``batch_size``, ``max_points``,
        ``scene_samples``) below 1.
    TypeError
        A count that is not an integer.
    """
    if not isinstance(cloud, LabeledCloud):
        raise InputError(f"predict needs a LabeledCloud, got {type(cloud).__name__}; wrap "
                         "arrays as LabeledCloud(xyz, rgb)")
    counts = {"votes": votes, "n_points": n_points, "batch_size": batch_size,
              "scene_samples": scene_samples}
    if max_points is not None:
        counts["max_points"] = max_points
    for name, value in counts.items():
        check_number(value, name, numbers.Integral, min_val=1)
    check_number(seed, "seed", numbers.Integral, min_val=0)
    precision.check_matmul_precision(matmul_precision)
    spec = input_spec or getattr(model, "input_spec", None) or InputSpec()
    if stride is None:
        stride = spec.column_size / 2
    if not 0 < stride <= spec.column_size:
        raise InputError(f"stride must lie in (0, column_size={spec.column_size}] metres so "
                         f"the columns cover the room, got {stride}")
    expected = getattr(model, "config", {}).get("in_channels")
    if expected is not None and expected != spec.n_channels:
        raise InputError(f"the model takes {expected} feature channels but input spec "
                         f"{spec.features} gives {spec.n_channels}; pass the input_spec the "
                         "model was trained with (load_model sets it)")
    if device is None:
        device = next(model.parameters()).device
    model = model.to(device)
    n_total = len(cloud)
    anchors = None  # every point
    if max_points is not None and n_total > max_points:
        pick = np.random.default_rng([seed, 0]).choice(n_total, size=max_points, replace=False)
        anchors = np.sort(pick)
    feats = room_features(cloud, spec, rows=anchors)  # the anchors' inputs, the room's frame
    inputs, uv = feats.inputs, feats.uv
    tasks = set(getattr(model, "tasks", ("seg", "scene")))
    if spec.sampling == "room":
        chunks = np.concatenate([partition(len(inputs), n_points, np.random.default_rng([seed, v]))
                                 for v in range(1, votes + 1)])
        runs = [(chunks, None, True, True)]
    else:
        runs = []
        if "seg" in tasks:
            columns, centers = column_chunks(uv, spec.column_size, stride, n_points, votes,
                                             seed, feats.frame.lo, feats.frame.hi)
            runs.append((columns, feats.frame.shift(centers), True, False))
        if "scene" in tasks:
            rng = np.random.default_rng([seed, votes + 1])
            rooms = np.stack([sample_indices(len(inputs), n_points, rng)
                              for _ in range(scene_samples)])
            runs.append((rooms, None, False, True))
    was_training = model.training
    model.eval()
    point_sum = scene_sum = None
    seen = np.zeros(len(inputs), np.float32)
    n_scene = n_samples = 0
    try:
        with precision.matmul_precision(matmul_precision):
            for chunks, shifts, want_seg, want_scene in runs:
                p, s = _run(model, inputs, chunks, shifts, batch_size, torch.device(device),
                            want_seg, want_scene)
                n_samples += len(chunks)
                if p is not None:
                    point_sum = p if point_sum is None else point_sum + p
                    seen += np.bincount(chunks.ravel(), minlength=len(inputs))
                if s is not None:
                    scene_sum = s if scene_sum is None else scene_sum + s
                    n_scene += len(chunks)
    finally:
        model.train(was_training)
    point_probs = None
    if point_sum is not None:
        point_probs = point_sum / seen[:, None]
        if anchors is not None:
            point_probs = _spread(point_probs, anchors, cloud.xyz)
    scene_probs = None if scene_sum is None else (scene_sum / n_scene).astype(np.float32)
    taxonomy = getattr(model, "taxonomy", None) or cloud.taxonomy
    logger.debug("predicted %d points with %d samples", n_total, n_samples)
    return Prediction(point_probs=point_probs, scene_probs=scene_probs, taxonomy=taxonomy,
                      n_samples=n_samples)


@torch.inference_mode()
def _run(model: torch.nn.Module, inputs: np.ndarray, chunks: np.ndarray,
         shifts: np.ndarray | None, batch_size: int, device: torch.device, want_seg: bool,
         want_scene: bool) -> tuple[np.ndarray | None, np.ndarray | None]:
    # per-anchor sums of class probabilities (M, C) and the sum of scene probabilities
    # (S,) over the samples chunks (K, n_points); shifts (K, 2) centre columns' x, y
    point_sum = scene_sum = None
    source = torch.from_numpy(inputs).to(device)  # moved once; batches are gathered there
    all_idx = torch.from_numpy(chunks).to(device)
    all_shift = None if shifts is None else torch.from_numpy(shifts).to(device)
    for start in range(0, len(chunks), batch_size):
        idx = all_idx[start:start + batch_size]
        points = source[idx]
        if all_shift is not None:
            points[:, :, :2] -= all_shift[start:start + batch_size, None, :]
        out = model(points)
        if want_seg and "seg_logits" in out:
            probs = out["seg_logits"].float().softmax(-1)
            if point_sum is None:
                point_sum = torch.zeros(len(inputs), probs.shape[-1], device=device)
            point_sum.index_add_(0, idx.reshape(-1), probs.reshape(-1, probs.shape[-1]))
        scene = scene_probabilities(out) if want_scene else None
        if scene is not None:
            total = scene.float().sum(dim=0)
            scene_sum = total if scene_sum is None else scene_sum + total
    return (None if point_sum is None else point_sum.cpu().numpy(),
            None if scene_sum is None else scene_sum.cpu().numpy())


def _spread(anchor_probs: np.ndarray, anchors: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    # anchors keep their own probabilities; other points: 3-NN inverse-distance weights
    out = np.empty((len(xyz), anchor_probs.shape[1]), dtype=np.float32)
    out[anchors] = anchor_probs
    rest = np.ones(len(xyz), bool)
    rest[anchors] = False
    rest = np.flatnonzero(rest)
    k = min(3, len(anchors))
    # pykdtree (OpenMP) in float64: the same neighbours and distances as scipy's cKDTree,
    # 30-40 % faster for a million 3-NN queries
    points = np.asarray(xyz, dtype=np.float64)
    tree = KDTree(np.ascontiguousarray(points[anchors]))
    dist, nn = tree.query(np.ascontiguousarray(points[rest]), k=k)
    _interpolate(anchor_probs, dist.reshape(len(rest), k), nn.reshape(len(rest), k), rest, out)
    return out


@numba.njit(cache=True, nogil=True)
def _interpolate(probs, dist, nn, rest, out):  # pragma: no cover (compiled)
    # out[rest[r]] = sum_k w_k probs[nn[r, k]], w = 1 / max(d, 1e-8) normalised, in
    # float64 and in k order (what the (R, k, C) einsum computed, without its
    # temporaries: 100 MB and more for a million points)
    n_rest, k = nn.shape
    weights = np.empty(k)
    acc = np.empty(probs.shape[1])
    for r in range(n_rest):
        total = 0.0
        for j in range(k):
            weights[j] = 1.0 / max(dist[r, j], 1e-8)
            total += weights[j]
        acc[:] = 0.0
        for j in range(k):
            w = weights[j] / total
            row = probs[nn[r, j]]
            for c in range(acc.size):
                acc[c] += w * row[c]
        out[rest[r]] = acc


def demo_model_path() -> Path:
    """Where the bundled demo checkpoint lives (``hybrid/assets/demo_model.pt``)."""
    from hybrid.assets import DEMO_MODEL

    return DEMO_MODEL


def load_demo_model(device: str | torch.device | None = None) -> torch.nn.Module:
    """The bundled dual-task model trained on the synthetic benchmark (eval mode).

    Its metrics, command, seed and wall time are in ``hybrid/assets/demo_model.json``.

    Raises
    ------
    CheckpointError
        When the asset is missing (create it with ``scripts/train_demo_model.sh``).
    """
    from hybrid.engine.checkpoint import load_model

    path = demo_model_path()
    if not path.is_file():
        raise CheckpointError(f"the bundled demo model {path} is missing; create it with "
                              "scripts/train_demo_model.sh")
    return load_model(path, device=device)
