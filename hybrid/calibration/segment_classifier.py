"""A segment classifier: the segment labelings' class scores from the model's segment
probabilities and the segment's shape and place in the room.

The segment argmax of [DetSMRF] decides on the geometric mean of the model's point
probabilities over each segment. The model sees a room as samples of 4096 points, so a
segment's own geometry (how high it sits, how far from the walls, how large and how
flat it is, its colour) is information the mean does not hold. This classifier, a small
multilayer perceptron fitted on validation rooms by :mod:`hybrid.calibration.fit`, maps
the mean log-probabilities and those measurements to class log-probabilities, which the
segment argmax and the segment MRF's unaries then use. It is not part of either paper;
``calibration.segment_classifier = None`` (or a calibration file without one) gives
[DetSMRF]'s unaries.

Features of segment v (:data:`SEGMENT_FEATURES`, in this order):

- ``logp_<class>``: mean over the segment's points of ``log max(p(c|x), floor)``, the
  model's probabilities before any temperature (``-`` [DetSMRF]'s unary);
- ``height_mean``, ``height_min``, ``height_max``, ``height_span``: point heights above
  the floor as fractions of the room height (floor: the frame's floor quantile; room
  height: 99th percentile of z minus the floor, at least 0.5 m);
- ``wall_distance``: mean distance (metres) to the nearest side of the room's oriented
  footprint rectangle (``frame="oriented"`` of :mod:`hybrid.engine.features`);
- ``extent_major``, ``extent_minor``: the segment's larger and smaller extent (metres)
  along the footprint axes;
- ``normal_z``: ``|n_z|`` of the segment's mean normal (1 horizontal, 0 vertical);
- ``log_share``: log of the segment's share of the segmented points (a share, not a
  count, so that it means the same at every point density);
- ``red``, ``green``, ``blue``: mean colour in [0, 1] (0.5 without colours);
- ``room_height``: the room height in metres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

import mrf
import segmentation
from hybrid.engine.features import InputSpec, frame_and_uv
from hybrid.errors import InputError

#: Features after the per-class mean log-probabilities, in order.
GEOMETRY_FEATURES: tuple[str, ...] = (
    "height_mean", "height_min", "height_max", "height_span", "wall_distance",
    "extent_major", "extent_minor", "normal_z", "log_share", "red", "green", "blue",
    "room_height")
#: Smallest room height (metres) the heights are divided by: a scan of a floor alone
#: would otherwise divide by ~0.
MIN_ROOM_HEIGHT = 0.5
#: Version of the stored form (:meth:`SegmentClassifier.to_dict`).
FORMAT_VERSION = 1


def feature_names(classes: Sequence[str]) -> tuple[str, ...]:
    """:data:`SEGMENT_FEATURES` for the class names ``classes``."""
    return tuple(f"logp_{name}" for name in classes) + GEOMETRY_FEATURES


def segment_features(xyz: np.ndarray, seg: segmentation.Segmentation, probs: np.ndarray,
                     floor: float = 1e-6) -> np.ndarray:
    """The features of every segment (see the module docstring).

    Parameters
    ----------
    xyz : ndarray of shape (n_points, 3), metres, z up
    seg : segmentation.Segmentation
        The cloud's segments (points outside every segment are ignored).
    probs : ndarray of shape (n_points, n_classes)
        The model's class probabilities.
    floor : float, default=1e-6
        Probability floor before the log.

    Returns
    -------
    ndarray of shape (n_segments, n_classes + len(GEOMETRY_FEATURES)), float64
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    n_seg = seg.n_segments
    mean_logp = -mrf.unary_from_point_probs(probs, seg.point_segment, floor, n_segments=n_seg)
    inside = seg.point_segment >= 0
    ids = seg.point_segment[inside]
    frame, uv = frame_and_uv(xyz, InputSpec(frame="oriented"))
    z = xyz[inside, 2]
    room_height = max(float(np.quantile(xyz[:, 2], 0.99)) - frame.floor, MIN_ROOM_HEIGHT)
    height = (z - frame.floor) / room_height
    uv = uv[inside]
    wall = np.minimum(uv - frame.lo, frame.hi - uv).min(axis=1)
    counts = np.bincount(ids, minlength=n_seg)
    sizes = np.maximum(counts, 1).astype(np.float64)

    def mean(values: np.ndarray) -> np.ndarray:
        return np.bincount(ids, weights=values, minlength=n_seg) / sizes

    def extreme(values: np.ndarray, ufunc: np.ufunc, start: float) -> np.ndarray:
        out = np.full(n_seg, start)
        ufunc.at(out, ids, values)
        return out

    h_min, h_max = extreme(height, np.minimum, np.inf), extreme(height, np.maximum, -np.inf)
    span = np.stack([extreme(uv[:, a], np.maximum, -np.inf) - extreme(uv[:, a], np.minimum,
                                                                       np.inf)
                     for a in (0, 1)], axis=1)
    colors = (np.full((n_seg, 3), 0.5) if seg.colors is None
              else np.asarray(seg.colors, dtype=np.float64) / 255.0)
    geometry = np.column_stack([
        mean(height), h_min, h_max, h_max - h_min, mean(wall), span.max(axis=1),
        span.min(axis=1), np.abs(seg.normals[:, 2]), np.log(sizes / max(len(ids), 1)), colors,
        np.full(n_seg, room_height)])
    out = np.concatenate([mean_logp, geometry], axis=1)
    # a segment without points (none are made, but the arrays allow it) scores as neutral
    out[counts == 0, mean_logp.shape[1]:] = 0.0
    return out


@dataclass(frozen=True, eq=False)
class SegmentClassifier:
    """A fitted multilayer perceptron over :func:`segment_features`.

    ``log_proba(F) = log_softmax(L_k(relu(... relu(L_1((F - mean) / scale)))))`` with
    ``L_i(h) = h @ W_i + b_i``.

    Attributes
    ----------
    classes : tuple of str
        Class names, in the order of the outputs (checked against the model's taxonomy).
    mean, scale : ndarray of shape (n_features,), float64
        Feature standardisation.
    weights : tuple of ndarray
        ``W_i`` of shape (fan_in, fan_out), float64.
    biases : tuple of ndarray
        ``b_i`` of shape (fan_out,), float64.
    fitted : dict
        How it was fitted (sizes, epochs, seed, rooms); informative only.
    """

    classes: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    fitted: dict

    @property
    def feature_names(self) -> tuple[str, ...]:
        return feature_names(self.classes)

    def log_proba(self, features: np.ndarray) -> np.ndarray:
        """Class log-probabilities (n_segments, n_classes), float64, of feature rows."""
        h = (np.asarray(features, dtype=np.float64) - self.mean) / self.scale
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            if i < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        h = h - h.max(axis=1, keepdims=True)
        return h - np.log(np.exp(h).sum(axis=1, keepdims=True))

    @classmethod
    def fit(cls, features: np.ndarray, truth: np.ndarray, classes: Sequence[str], *,
            hidden: Sequence[int] = (128, 128), epochs: int = 80, class_balance: float = 0.5,
            weight_decay: float = 1e-4, lr: float = 3e-3, batch_size: int = 512,
            seed: int = 0) -> SegmentClassifier:
        """Fit on segments with known point labels.

        Each segment is one sample of its majority class, weighted by its point count
        times ``(total points / points of its class) ** class_balance`` (0: every point
        counts the same; 1: every class does), so that the fit trades points the way
        mIoU does rather than oAcc. Adam with a one-cycle learning-rate schedule, full
        passes over shuffled batches; deterministic for a given ``seed`` on the CPU.

        Parameters
        ----------
        features : ndarray of shape (n_segments, n_features)
        truth : ndarray of shape (n_segments, n_classes)
            Labeled points of each class in each segment; segments without any are
            skipped.
        classes : sequence of str
        hidden : sequence of int, default=(128, 128)
            Hidden layer widths.

        Raises
        ------
        InputError
            Shapes that do not match, or no labeled segment.
        """
        import torch

        features = np.asarray(features, dtype=np.float64)
        truth = np.asarray(truth, dtype=np.float64)
        classes = tuple(classes)
        if features.ndim != 2 or features.shape[1] != len(feature_names(classes)):
            raise InputError(f"segment features must be (n, {len(feature_names(classes))}), "
                             f"got {features.shape}")
        if truth.shape != (len(features), len(classes)):
            raise InputError(f"segment truth must be ({len(features)}, {len(classes)}), "
                             f"got {truth.shape}")
        points = truth.sum(axis=1)
        keep = points > 0
        if not keep.any():
            raise InputError("the segment classifier needs at least one labeled segment")
        x, target, points = features[keep], truth[keep].argmax(axis=1), points[keep]
        per_class = np.bincount(target, weights=points, minlength=len(classes)) + 1.0
        weight = points * (per_class.sum() / per_class)[target] ** class_balance
        weight /= weight.mean()
        mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6

        generator = torch.Generator().manual_seed(seed)
        torch.manual_seed(seed)
        widths = [x.shape[1], *hidden, len(classes)]
        layers: list[torch.nn.Module] = []
        for i in range(len(widths) - 1):
            layers.append(torch.nn.Linear(widths[i], widths[i + 1], dtype=torch.float64))
            if i < len(widths) - 2:
                layers.append(torch.nn.ReLU())
        net = torch.nn.Sequential(*layers)
        inputs = torch.from_numpy((x - mean) / scale)
        labels = torch.from_numpy(target)
        sample_weight = torch.from_numpy(weight)
        optimizer = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=weight_decay)
        steps = -(-len(inputs) // batch_size)
        schedule = torch.optim.lr_scheduler.OneCycleLR(optimizer, lr,
                                                       total_steps=epochs * steps)
        for _ in range(epochs):
            order = torch.randperm(len(inputs), generator=generator)
            for start in range(0, len(inputs), batch_size):
                batch = order[start:start + batch_size]
                loss = torch.nn.functional.cross_entropy(
                    net(inputs[batch]), labels[batch], reduction="none")
                loss = (loss * sample_weight[batch]).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                schedule.step()
        linear = [m for m in net if isinstance(m, torch.nn.Linear)]
        return cls(classes=classes, mean=mean, scale=scale,
                   weights=tuple(m.weight.detach().numpy().T.copy() for m in linear),
                   biases=tuple(m.bias.detach().numpy().copy() for m in linear),
                   fitted={"segments": int(keep.sum()), "hidden": list(hidden),
                           "epochs": epochs, "class_balance": class_balance,
                           "weight_decay": weight_decay, "seed": seed})

    # --- stored form ------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """Plain containers (JSON) of the classifier; :meth:`from_dict` reads them back."""
        return {"version": FORMAT_VERSION, "classes": list(self.classes),
                "features": list(self.feature_names),
                "mean": self.mean.tolist(), "scale": self.scale.tolist(),
                "weights": [w.tolist() for w in self.weights],
                "biases": [b.tolist() for b in self.biases], "fitted": dict(self.fitted)}

    @classmethod
    def from_dict(cls, data: Mapping) -> SegmentClassifier:
        """The classifier of :meth:`to_dict`'s output, checked.

        Raises
        ------
        InputError
            Another version, missing entries, non-finite numbers or shapes that do not
            chain from the features to the classes.
        """
        if not isinstance(data, Mapping) or data.get("version") != FORMAT_VERSION:
            raise InputError(f"segment_classifier: expected a mapping of version "
                             f"{FORMAT_VERSION}")
        try:
            classes = tuple(str(c) for c in data["classes"])
            mean = np.asarray(data["mean"], dtype=np.float64)
            scale = np.asarray(data["scale"], dtype=np.float64)
            weights = tuple(np.asarray(w, dtype=np.float64) for w in data["weights"])
            biases = tuple(np.asarray(b, dtype=np.float64) for b in data["biases"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"segment_classifier: malformed ({exc})") from None
        names = feature_names(classes)
        if list(data.get("features", names)) != list(names):
            raise InputError("segment_classifier: its features are not this version's "
                             f"({len(names)} expected); refit the calibration")
        width = len(names)
        ok = mean.shape == scale.shape == (width,) and len(weights) == len(biases) > 0
        for w, b in zip(weights, biases, strict=False):
            ok = ok and w.ndim == 2 and w.shape[0] == width and b.shape == (w.shape[1],)
            width = w.shape[1] if w.ndim == 2 else -1
        ok = ok and width == len(classes)
        if not ok:
            raise InputError("segment_classifier: layer shapes do not chain from "
                             f"{len(names)} features to {len(classes)} classes")
        arrays = (mean, scale, *weights, *biases)
        if not all(np.isfinite(a).all() for a in arrays) or not (scale > 0).all():
            raise InputError("segment_classifier: holds non-finite numbers or a scale <= 0")
        return cls(classes=classes, mean=mean, scale=scale, weights=weights, biases=biases,
                   fitted=dict(data.get("fitted", {})))
