"""`Calibrator`: fit the pipeline's free values on a validation split.

One :meth:`HybridLabeler.prepare` per room (inference and region growing, the
expensive stages) is cached; every candidate is scored from that cache:

1. **Temperatures** of the class and of the scene probabilities: the T minimising the
   NLL of the true labels (:func:`fit_temperature`; class NLL over at most
   ``nll_points`` labeled points drawn from all rooms).
2. **Class biases** (:mod:`hybrid.calibration.bias`): per-class log-biases of the
   labelings' decisions, by coordinate ascent over ``bias_grid``: one set on the pooled
   mIoU of the segment argmax (segments and the points outside them as decision units)
   for the segment labelings, one on that of the point argmax (the points the class
   temperature is fitted on) for the point argmax and the voxel MRF. Each is scaled by the
   shrinkage of best ``bias_folds``-fold cross-validated mIoU (rooms split into folds)
   and kept when that held-out mIoU gains ``min_gain`` over no biases. The reported
   probabilities stay unbiased.
3. **Segment classifier** (:mod:`hybrid.calibration.segment_classifier`): a small MLP
   from each segment's mean log-probabilities and geometry to its class, fitted on the
   rooms of all but one of ``classifier_folds`` folds and scored on the held-out fold;
   kept when that out-of-fold segment-argmax mIoU gains ``min_gain`` over the biased
   segment argmax, then fitted again on every room. Its out-of-fold scores are then the
   segment unaries of steps 4 and 6, so those see the labels of rooms it was not fitted on.
4. **Segment MRF**: every ``unary_scale`` x ``edge_weights`` x ``eta`` x ``lam`` of the grid, with the
   calibrated class probabilities and the segment biases (or the classifier's scores); the best pooled mIoU of the segment-MRF
   labels wins (``lam = 0`` is the segment argmax, so the MRF cannot lose to it on the
   validation rooms), unless it gains less than ``min_gain`` over the best ``lam = 0``
   entry: then the MRF stays off. Ties go to the earlier grid entry.
5. **Voxel MRF**: ``voxel.lam`` the same way (best mIoU of the voxel-MRF labels, the
   same ``min_gain`` over ``lam = 0``).
6. **Rules**: every ``delta`` x presence thresholds, on the labels of the fitted segment
   MRF and the calibrated scene probabilities, beside the likelihood scoring (each
   ``likelihood_weight`` x presence fraction) and the logistic scoring (each
   ``logistic_l2``), both scored out of fold (a candidate of these two whose held-out
   posterior has a higher log-loss than the model's own scene probabilities is
   overfitted and not chosen). Each scoring's choice is cross-validated
   over ``rules_folds`` folds of rooms (each fold decided by the candidate of that scoring
   that wins on the others); the scoring of best held-out scene accuracy is taken, and
   within it the candidate of best scene accuracy on every room, ties going to the one
   that changes fewest scenes, then to the earlier candidate. The correction stays on
   only when that held-out accuracy gains ``min_gain`` over the model alone; otherwise
   ``delta`` is 0 and it changes nothing.

Finally the rooms are labeled by the pipeline itself with the starting config and with
the fitted one (:func:`hybrid.pipeline.ablation.evaluate_modes`): the ``before`` and
``after`` scores of the calibration file.
"""

from __future__ import annotations

import logging
import numbers
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from datetime import datetime, timezone
from typing import Any

import numpy as np
from tqdm import tqdm

import mrf
import rules
from estimator_base import BaseEstimator
from hybrid import __version__
from hybrid.calibration.bias import apply_class_bias, check_class_bias, shrink_class_bias
from hybrid.calibration.file import Calibration
from hybrid.calibration.grids import (
    DEFAULT_BIAS_GRID,
    DEFAULT_BIAS_SHRINKAGES,
    DEFAULT_DELTAS,
    DEFAULT_ETAS,
    DEFAULT_LAMS,
    DEFAULT_LIKELIHOOD_WEIGHTS,
    DEFAULT_LOGISTIC_L2S,
    DEFAULT_MIN_GAIN,
    DEFAULT_PRESENCE_FRACTIONS,
    DEFAULT_PRESENCE_POINTS,
    DEFAULT_VOXEL_LAMS,
)
from hybrid.calibration.segment_classifier import SegmentClassifier, segment_features
from hybrid.calibration.temperature import apply_temperature, fit_temperature, temperature_nll
from hybrid.config import check_number
from hybrid.data.cloud import LabeledCloud
from hybrid.errors import InputError
from hybrid.metrics import confusion_matrix, segmentation_scores
from hybrid.pipeline.ablation import evaluate_modes
from hybrid.pipeline.config import EDGE_WEIGHTS, UNARY_SCALES, PipelineConfig
from hybrid.pipeline.labeler import (
    HybridLabeler,
    PreparedCloud,
    presence_rules,
    segment_instances,
    segment_unary,
    segment_weights,
)

logger = logging.getLogger(__name__)



class Calibrator(BaseEstimator):
    """Fit temperatures, MRF and rules values of a :class:`HybridLabeler` on labeled rooms.

    Parameters
    ----------
    temperatures : bool, default=True
        Fit the class and scene temperatures; False keeps the labeler's.
    class_bias : bool, default=True
        Fit per-class decision biases (segment and point labelings); False keeps the
        labeler's.
    bias_grid : sequence of float
        Candidate values of each class bias
        (:data:`~hybrid.calibration.grids.DEFAULT_BIAS_GRID`).
    bias_shrinkages : sequence of float in [0, 1]
        Scale factors of the fitted biases that cross-validation chooses from.
    bias_folds : int >= 2, default=2
        Folds of rooms (room ``i`` in fold ``i % bias_folds``) for that choice.
    segment_classifier : bool, default=True
        Fit a :class:`~hybrid.calibration.segment_classifier.SegmentClassifier` for the
        segment labelings, kept when its out-of-fold segment-argmax mIoU gains
        ``min_gain`` over the biased segment argmax; the segment-MRF grid and the rules
        are then fitted on its out-of-fold labels, as unseen rooms would get them.
    classifier_folds : int >= 2, default=2
        Folds of rooms (room ``i`` in fold ``i % classifier_folds``) of that choice.
    classifier_hidden : sequence of int, default=(128, 128)
        Hidden layer widths of the classifier.
    classifier_epochs : int >= 1, default=80
    lams, etas : sequence of float
        Segment-MRF grid of lambda (>= 0) and eta (in [0, 1]).
    edge_weights : sequence of str, default=all of :data:`~hybrid.pipeline.EDGE_WEIGHTS`
    unary_scales : sequence of str, default=all of :data:`~hybrid.pipeline.UNARY_SCALES`
    voxel_lams : sequence of float, optional
        Voxel-MRF lambda grid; empty: keep ``voxel.lam``.
    deltas : sequence of float in [0, 1]
        Rules delta grid; empty: keep the rules values (and no likelihood scoring).
    presence_min_points : sequence of int >= 1
    presence_min_fractions : sequence of float in [0, 1]
        Presence-threshold grids of the rules.
    likelihood_weights : sequence of float in [0, 1]
        Weights of the likelihood scoring (:class:`rules.SceneLikelihood`) tried beside
        the rules, each with every presence fraction (its detection threshold,
        :func:`rules.detected`); empty: the rules' scoring only.
        Each room is scored with detection rates fitted on the other folds' rooms.
    logistic_l2s : sequence of float > 0
        Penalties of the logistic scoring (:class:`rules.SceneLogistic`) tried beside
        them; each room is scored by a model fitted on the other folds' rooms. Empty: no
        logistic scoring.
    rules_folds : int >= 2, default=2
        Folds of rooms (room ``i`` in fold ``i % rules_folds``) that cross-validate the
        choice among the rules, likelihood and logistic candidates.
    min_gain : float, default=0.005
        Validation mIoU a lambda > 0 (segment or voxel MRF), or a set of class biases,
        must gain over lambda = 0 (no biases) to be chosen, and cross-validated scene
        accuracy the rules must gain over the model alone to stay on
        (:data:`~hybrid.calibration.grids.DEFAULT_MIN_GAIN`); 0 takes the best.
    nll_points : int, default=200000
        Most labeled points the class temperature is fitted on.
    seed : int, default=0
        Draw of those points.

    Attributes
    ----------
    prepared_ : list of PreparedCloud
        The cached inference and segmentation of every room.
    class_temperature_, scene_temperature_ : float
    segment_class_bias_, point_class_bias_ : list of float or None
        One log-bias per class for the segment and for the point labelings (None: no
        biases).
    segment_classifier_ : SegmentClassifier or None
        Fitted on every room when kept.
    mrf_ : dict
        ``lam``, ``eta``, ``edge_weights``, ``unary_scale`` chosen.
    voxel_lam_ : float or None
    rules_ : dict
        ``scoring``, ``delta``, ``presence_min_points``, ``presence_min_fraction`` chosen,
        under likelihood scoring ``likelihood_weight`` and ``detection_rates``, under
        logistic scoring ``scene_logistic`` (each fitted on every room); empty without
        rules; ``delta`` 0 and ``scoring`` "rules" when cross-validation switched the
        correction off.
    search_ : dict
        Every candidate's score.
    validation_ : dict
        ``before`` and ``after`` reports of :func:`~hybrid.pipeline.ablation.evaluate_modes`.
    config_ : PipelineConfig
        The labeler's config with the fitted values.
    calibration_ : Calibration
        Everything above as a calibration file (``calibration_.save(path)``).

    Examples
    --------
    >>> cal = Calibrator().fit(HybridLabeler.from_files(), val_rooms)   # doctest: +SKIP
    >>> cal.calibration_.save("calibration.json")                      # doctest: +SKIP
    """

    def __init__(self, *, temperatures: bool = True, class_bias: bool = True,
                 bias_grid: Sequence[float] = DEFAULT_BIAS_GRID,
                 bias_shrinkages: Sequence[float] = DEFAULT_BIAS_SHRINKAGES,
                 bias_folds: int = 2, segment_classifier: bool = True,
                 classifier_folds: int = 2, classifier_hidden: Sequence[int] = (128, 128),
                 classifier_epochs: int = 80, lams: Sequence[float] = DEFAULT_LAMS,
                 etas: Sequence[float] = DEFAULT_ETAS,
                 edge_weights: Sequence[str] = tuple(EDGE_WEIGHTS),
                 unary_scales: Sequence[str] = tuple(UNARY_SCALES),
                 voxel_lams: Sequence[float] = DEFAULT_VOXEL_LAMS,
                 deltas: Sequence[float] = DEFAULT_DELTAS,
                 presence_min_points: Sequence[int] = DEFAULT_PRESENCE_POINTS,
                 presence_min_fractions: Sequence[float] = DEFAULT_PRESENCE_FRACTIONS,
                 likelihood_weights: Sequence[float] = DEFAULT_LIKELIHOOD_WEIGHTS,
                 logistic_l2s: Sequence[float] = DEFAULT_LOGISTIC_L2S,
                 rules_folds: int = 2, min_gain: float = DEFAULT_MIN_GAIN, nll_points: int = 200_000,
                 seed: int = 0) -> None:
        self.temperatures = temperatures
        self.class_bias = class_bias
        self.bias_grid = bias_grid
        self.bias_shrinkages = bias_shrinkages
        self.bias_folds = bias_folds
        self.segment_classifier = segment_classifier
        self.classifier_folds = classifier_folds
        self.classifier_hidden = classifier_hidden
        self.classifier_epochs = classifier_epochs
        self.lams = lams
        self.etas = etas
        self.edge_weights = edge_weights
        self.unary_scales = unary_scales
        self.voxel_lams = voxel_lams
        self.deltas = deltas
        self.presence_min_points = presence_min_points
        self.presence_min_fractions = presence_min_fractions
        self.likelihood_weights = likelihood_weights
        self.logistic_l2s = logistic_l2s
        self.rules_folds = rules_folds
        self.min_gain = min_gain
        self.nll_points = nll_points
        self.seed = seed

    def _validate_params(self) -> dict[str, Any]:
        """The parameters, checked and normalised (``fit`` does it first).

        Returns
        -------
        dict
            :meth:`get_params`'s keys; grids as tuples of
            Python float/int/str, ``nll_points`` and ``seed`` as int.

        Raises
        ------
        InputError
            An empty grid that needs a value, a grid value out of range, or an unknown
            edge weighting or unary scale.
        ValueError
            ``nll_points`` below 1, a negative ``seed`` or ``min_gain`` outside [0, 1].
        TypeError
            ``nll_points`` or ``seed`` not an integer, ``min_gain`` not a number.
        """
        params = self.get_params()

        def floats(name: str, low: float, high: float, allow_empty: bool) -> None:
            values = tuple(params[name])
            if not values and not allow_empty:
                raise InputError(f"{name} needs at least one value")
            bad = [v for v in values if isinstance(v, bool) or not isinstance(v, numbers.Real)
                   or not low <= v <= high]
            if bad:
                raise InputError(f"{name} must hold numbers in [{low}, {high}], got {bad}")
            params[name] = tuple(float(v) for v in values)

        def integers(name: str) -> None:
            values = tuple(params[name])
            if any(isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1
                   for v in values):
                raise InputError(f"{name} must hold integers >= 1, got {list(values)}")
            params[name] = tuple(int(v) for v in values)

        def choices(name: str, known: Sequence[str]) -> None:
            values = tuple(params[name])
            if not values or any(v not in known for v in values):
                raise InputError(f"{name} must be a non-empty subset of {', '.join(known)}, "
                                 f"got {list(values)}")
            params[name] = tuple(str(v) for v in values)

        floats("bias_grid", -20.0, 20.0, not params["class_bias"])
        floats("bias_shrinkages", 0.0, 1.0, not params["class_bias"])
        floats("lams", 0.0, float("inf"), False)
        floats("etas", 0.0, 1.0, False)
        floats("voxel_lams", 0.0, float("inf"), True)
        floats("deltas", 0.0, 1.0, True)
        floats("presence_min_fractions", 0.0, 1.0, True)
        floats("likelihood_weights", 0.0, 1.0, True)
        floats("logistic_l2s", 1e-9, 1e9, True)
        choices("edge_weights", EDGE_WEIGHTS)
        choices("unary_scales", UNARY_SCALES)
        integers("presence_min_points")
        integers("classifier_hidden")
        params["bias_folds"] = check_number(params["bias_folds"], "bias_folds",
                                            numbers.Integral, min_val=2)
        params["rules_folds"] = check_number(params["rules_folds"], "rules_folds",
                                             numbers.Integral, min_val=2)
        params["classifier_folds"] = check_number(params["classifier_folds"],
                                                  "classifier_folds", numbers.Integral,
                                                  min_val=2)
        params["classifier_epochs"] = check_number(params["classifier_epochs"],
                                                   "classifier_epochs", numbers.Integral,
                                                   min_val=1)
        if not isinstance(params["segment_classifier"], bool):
            raise InputError(f"segment_classifier must be true or false, got "
                             f"{params['segment_classifier']!r}")
        params["nll_points"] = check_number(params["nll_points"], "nll_points",
                                            numbers.Integral, min_val=1)
        params["seed"] = check_number(params["seed"], "seed", numbers.Integral, min_val=0)
        params["min_gain"] = float(check_number(params["min_gain"], "min_gain", numbers.Real,
                                                min_val=0.0, max_val=1.0))
        return params

    def fit(self, labeler: HybridLabeler, rooms: Sequence[LabeledCloud], *,
            progress: bool = True, fitted_on: dict | None = None,
            prepared: Sequence[PreparedCloud] | None = None) -> Calibrator:
        """Fit every value on ``rooms`` (labeled, with scenes).

        Parameters
        ----------
        labeler : HybridLabeler
            Its model, rules and config (the starting point: ``before``).
        rooms : sequence of LabeledCloud
            Validation rooms with point labels and a scene label.
        progress : bool, default=True
        fitted_on : dict, optional
            Provenance written into the file (data set, split, model, rules).
        prepared : sequence of PreparedCloud, optional
            ``labeler.prepare(room)`` of every room, when already computed.

        Returns
        -------
        self
        """
        self._validate_params()
        started = time.perf_counter()
        rooms = list(rooms)
        if not rooms:
            raise InputError("calibration needs at least one labeled room")
        for room in rooms:
            if room.scene < 0 or not room.has_labels:
                raise InputError(f"room {room.name!r} has no scene or point labels to fit on")
        base = labeler.config
        if prepared is None:
            prepared = [labeler.prepare(room) for room in
                        tqdm(rooms, desc="inference + segmentation", unit="room",
                             disable=not progress or None)]
        elif len(prepared) != len(rooms):
            raise InputError(f"prepared has {len(prepared)} entries for {len(rooms)} rooms")
        self.prepared_ = list(prepared)
        has_scene = all(p.scene_probs is not None for p in self.prepared_)

        self._fit_temperatures(rooms, base, has_scene)
        probs = [apply_temperature(p.point_probs, self.class_temperature_)
                 for p in self.prepared_]
        n_classes = labeler.taxonomy.n_classes
        bias_search = self._fit_class_biases(rooms, probs, base, n_classes)
        # the MRF and rules grids decide on the biased probabilities, as the labeler does
        point_probs = [apply_class_bias(p, self.point_class_bias_) for p in probs]
        probs = [apply_class_bias(p, self.segment_class_bias_) for p in probs]
        truth = [_RoomTruth(room, p, n_classes, room_probs) for room, p, room_probs
                 in zip(rooms, self.prepared_, probs, strict=True)]
        self.search_ = {"temperature": {
            "class_nll_before": self._class_nll(rooms, 1.0),
            "class_nll_after": self._class_nll(rooms, self.class_temperature_),
            "scene_nll_before": self._scene_nll(rooms, 1.0) if has_scene else None,
            "scene_nll_after": (self._scene_nll(rooms, self.scene_temperature_)
                                if has_scene else None)},
            "class_bias": bias_search}
        classifier_log_probs = self._fit_segment_classifier(rooms, probs, truth, labeler,
                                                            base)
        labels = self._fit_segment_mrf(probs, truth, base, progress, classifier_log_probs)
        self._fit_voxel_mrf(rooms, point_probs, truth, base, progress)
        config = replace(
            base, calibration=replace(base.calibration, file="<fitted>",
                                      class_temperature=self.class_temperature_,
                                      scene_temperature=self.scene_temperature_,
                                      segment_class_bias=self.segment_class_bias_,
                                      point_class_bias=self.point_class_bias_,
                                      segment_classifier=self.segment_classifier_ is not None),
            mrf=replace(base.mrf, **self.mrf_),
            voxel=replace(base.voxel, lam=self.voxel_lam_))
        self.rules_ = {}
        if labeler.rules is not None and base.rules.enabled and has_scene and list(self.deltas):
            self._fit_rules(rooms, labels, truth, labeler, config)
            config = replace(config, rules=replace(config.rules, **self.rules_))
        self.config_ = config

        after = HybridLabeler(labeler.model, labeler.rules, config=config,
                              segment_classifier=self.segment_classifier_)
        self.validation_ = {
            "before": _summary(evaluate_modes(labeler, rooms, progress=progress,
                                              prepared=self.prepared_)),
            "after": _summary(evaluate_modes(after, rooms, progress=progress,
                                             prepared=self.prepared_))}
        self.seconds_ = time.perf_counter() - started
        values = {"calibration": {"class_temperature": self.class_temperature_,
                                  "scene_temperature": self.scene_temperature_,
                                  "segment_class_bias": self.segment_class_bias_,
                                  "point_class_bias": self.point_class_bias_,
                                  "segment_classifier": self.segment_classifier_ is not None},
                  "mrf": dict(self.mrf_), "voxel": {"lam": self.voxel_lam_}}
        if self.rules_:
            values["rules"] = dict(self.rules_)
        self.calibration_ = Calibration(
            values=values, validation=self.validation_,
            fitted_on={"rooms": len(rooms), **(fitted_on or {})}, search=self.search_,
            segment_classifier=(None if self.segment_classifier_ is None
                                else self.segment_classifier_.to_dict()),
            meta={"created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "hybrid": __version__, "seconds": round(self.seconds_, 1),
                  "grid": self._grid()})
        return self

    # --- stages ---------------------------------------------------------------------------

    def _grid(self) -> dict:
        return {"class_bias": self.class_bias, "bias_grid": list(self.bias_grid),
                "bias_shrinkages": list(self.bias_shrinkages), "bias_folds": self.bias_folds,
                "lams": list(self.lams), "etas": list(self.etas),
                "edge_weights": list(self.edge_weights),
                "unary_scales": list(self.unary_scales), "voxel_lams": list(self.voxel_lams),
                "deltas": list(self.deltas), "presence_min_points": list(self.presence_min_points),
                "presence_min_fractions": list(self.presence_min_fractions),
                "likelihood_weights": list(self.likelihood_weights),
                "logistic_l2s": list(self.logistic_l2s),
                "rules_folds": self.rules_folds,
                "temperatures": self.temperatures, "nll_points": self.nll_points}

    def _class_samples(self, rooms: Sequence[LabeledCloud], probs: list[np.ndarray] | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # labeled points of every room, at most nll_points in all (a seeded uniform draw,
        # so every call of one fit sees the same points), with the model's probabilities
        # or the given ones: probabilities, labels and the index of each point's room
        probs = probs or [p.point_probs for p in self.prepared_]
        probs = np.concatenate([room_probs[r.labels >= 0]
                                for r, room_probs in zip(rooms, probs, strict=True)])
        labels = np.concatenate([r.labels[r.labels >= 0] for r in rooms])
        room_index = np.repeat(np.arange(len(rooms)), [int((r.labels >= 0).sum()) for r in rooms])
        if len(labels) > self.nll_points:
            pick = np.random.default_rng(self.seed).choice(len(labels), self.nll_points,
                                                           replace=False)
            probs, labels, room_index = probs[pick], labels[pick], room_index[pick]
        return probs, labels, room_index

    def _class_nll(self, rooms: Sequence[LabeledCloud], temperature: float) -> float:
        return temperature_nll(*self._class_samples(rooms)[:2], temperature)

    def _scene_nll(self, rooms: Sequence[LabeledCloud], temperature: float) -> float:
        return temperature_nll(np.stack([p.scene_probs for p in self.prepared_]),
                               np.array([r.scene for r in rooms]), temperature)

    def _fit_temperatures(self, rooms: Sequence[LabeledCloud], base: PipelineConfig,
                          has_scene: bool) -> None:
        cal = base.calibration
        self.class_temperature_ = float(cal.class_temperature)
        self.scene_temperature_ = float(cal.scene_temperature)
        if not self.temperatures:
            return
        self.class_temperature_ = fit_temperature(*self._class_samples(rooms)[:2])
        if has_scene:
            self.scene_temperature_ = fit_temperature(
                np.stack([p.scene_probs for p in self.prepared_]),
                np.array([r.scene for r in rooms]))
        logger.info("temperatures: classes %.3f, scenes %.3f", self.class_temperature_,
                    self.scene_temperature_)

    def _fit_class_biases(self, rooms: Sequence[LabeledCloud], probs: list[np.ndarray],
                          base: PipelineConfig, n_classes: int) -> dict | None:
        # sets segment_class_bias_ and point_class_bias_; returns what the search saw
        floor = base.mrf.floor
        for kind in ("segment", "point"):
            key = f"{kind}_class_bias"
            start = check_class_bias(getattr(base.calibration, key), n_classes, key)
            setattr(self, f"{key}_", None if start is None else start.tolist())
        if not self.class_bias:
            return None
        units = [_RoomTruth(room, p, n_classes, room_probs).decision_units(room_probs, floor)
                 for room, p, room_probs in zip(rooms, self.prepared_, probs, strict=True)]
        point_probs, point_labels, point_rooms = self._class_samples(rooms, probs)
        decision_units = {
            "segment": (np.concatenate([u[0] for u in units]),
                        np.concatenate([u[1] for u in units]),
                        np.repeat(np.arange(len(units)), [len(u[0]) for u in units])),
            "point": (np.log(np.maximum(point_probs, floor)), point_labels, point_rooms)}
        search = {}
        for kind, (scores, truth, groups) in decision_units.items():
            fit = shrink_class_bias(scores, truth, groups, self.bias_grid, self.bias_shrinkages,
                                    folds=self.bias_folds)
            cv = fit["cv_miou"]
            gain = (cv[fit["shrinkage"]] - cv[min(cv)] if cv
                    else fit["miou_after"] - fit["miou_before"])
            kept = bool(gain >= self.min_gain and fit["bias"].any())
            setattr(self, f"{kind}_class_bias_", fit["bias"].tolist() if kept else None)
            search[kind] = {"applied": fit["bias"].tolist(), "fitted": fit["fitted"].tolist(),
                            "shrinkage": fit["shrinkage"], "kept": kept,
                            "cv_miou": {str(v): m for v, m in cv.items()},
                            "miou_before": fit["miou_before"], "miou_after": fit["miou_after"]}
            logger.info("%s class biases: %s x %.2f (%s-argmax val mIoU %.4f -> %.4f)", kind,
                        np.round(fit["fitted"], 2).tolist(), fit["shrinkage"], kind,
                        fit["miou_before"], fit["miou_after"])
        return search

    def _fit_segment_classifier(self, rooms: Sequence[LabeledCloud], probs: list[np.ndarray],
                                truth: list[_RoomTruth], labeler: HybridLabeler,
                                base: PipelineConfig) -> list[np.ndarray] | None:
        # sets segment_classifier_; returns every room's out-of-fold segment
        # log-probabilities when the classifier is kept, else None
        self.segment_classifier_ = None
        if not self.segment_classifier:
            return None
        floor, classes = base.mrf.floor, labeler.taxonomy.classes
        features = [segment_features(room.xyz, p.grower.segmentation_, p.point_probs, floor)
                    for room, p in zip(rooms, self.prepared_, strict=True)]
        hists = [t.hist for t in truth]
        options = {"hidden": self.classifier_hidden, "epochs": self.classifier_epochs,
                   "seed": self.seed}
        fold_of_room = np.arange(len(rooms)) % self.classifier_folds
        out_of_fold: list[np.ndarray | None] = [None] * len(rooms)
        for fold in range(self.classifier_folds):
            train = np.flatnonzero(fold_of_room != fold)
            held = np.flatnonzero(fold_of_room == fold)
            if len(train) == 0 or len(held) == 0 or not any(hists[i].any() for i in train):
                continue
            fitted = SegmentClassifier.fit(np.concatenate([features[i] for i in train]),
                                           np.concatenate([hists[i] for i in train]),
                                           classes, **options)
            for i in held:
                out_of_fold[i] = fitted.log_proba(features[i])
        n = truth[0].n_classes
        before = sum((t.segment_confusion(segment_unary(p, t.segmentation, floor).argmin(axis=1))
                      for t, p in zip(truth, probs, strict=True)), np.zeros((n, n), np.int64))
        complete = all(lp is not None for lp in out_of_fold)
        after = (sum((t.segment_confusion(lp.argmax(axis=1))
                      for t, lp in zip(truth, out_of_fold, strict=True)),
                     np.zeros((n, n), np.int64)) if complete else None)
        miou_before = segmentation_scores(before).miou
        miou_after = segmentation_scores(after).miou if complete else None
        kept = bool(complete and miou_after - miou_before >= self.min_gain)
        self.search_["segment_classifier"] = {
            "folds": self.classifier_folds, "segments": int(sum(len(f) for f in features)),
            "segment_argmax_miou": miou_before, "out_of_fold_miou": miou_after, "kept": kept}
        logger.info("segment classifier: out-of-fold segment-argmax val mIoU %s against %.4f "
                    "(%s)", "n/a" if miou_after is None else f"{miou_after:.4f}", miou_before,
                    "kept" if kept else "not kept")
        if not kept:
            return None
        self.segment_classifier_ = SegmentClassifier.fit(
            np.concatenate(features), np.concatenate(hists), classes, **options)
        return out_of_fold

    def _fit_segment_mrf(self, probs: list[np.ndarray], truth: list[_RoomTruth],
                         base: PipelineConfig, progress: bool,
                         log_probs: list[np.ndarray] | None = None) -> list[np.ndarray]:
        # log_probs: the segment classifier's per room, or None for the probabilities' mean
        cfg = base.mrf
        keys = [(u, w, eta, lam) for u in self.unary_scales for w in self.edge_weights
                for eta in self.etas for lam in self.lams]
        confusion = {key: np.zeros((truth[0].n_classes,) * 2, np.int64) for key in keys}
        labels: dict[tuple, list[np.ndarray]] = {key: [] for key in keys}
        log_probs = log_probs or [None] * len(truth)
        for p, t, room_probs, room_log_probs in tqdm(
                list(zip(self.prepared_, truth, probs, log_probs, strict=True)),
                desc="segment MRF grid", unit="room", disable=not progress or None):
            seg = p.grower.segmentation_
            unaries = {u: segment_unary(room_probs, seg, cfg.floor, u, room_log_probs)
                       for u in self.unary_scales}
            for u, w, eta, lam in keys:
                weights = segment_weights(seg, lam, eta, w)
                node = mrf.solve(unaries[u], seg.edges, weights, cfg.method,
                                 max_cycles=cfg.max_cycles).labels
                confusion[(u, w, eta, lam)] += t.segment_confusion(node)
                labels[(u, w, eta, lam)].append(node)
        scores = {key: segmentation_scores(m) for key, m in confusion.items()}
        best = pick_lambda(keys, scores, lambda key: key[3] == 0, self.min_gain)
        self.mrf_ = {"unary_scale": best[0], "edge_weights": best[1], "eta": float(best[2]),
                     "lam": float(best[3])}
        self.search_["segment_mrf"] = [
            {"unary_scale": u, "edge_weights": w, "eta": eta, "lam": lam,
             "miou": scores[(u, w, eta, lam)].miou, "oacc": scores[(u, w, eta, lam)].oacc}
            for (u, w, eta, lam) in keys]
        logger.info("segment MRF: %s (val mIoU %.4f)", self.mrf_, scores[best].miou)
        return labels[best]

    def _fit_voxel_mrf(self, rooms: Sequence[LabeledCloud], probs: list[np.ndarray],
                       truth: list[_RoomTruth], base: PipelineConfig, progress: bool) -> None:
        self.voxel_lam_ = base.voxel.lam
        if not list(self.voxel_lams):
            return
        cfg, vox = base.mrf, base.voxel
        n = truth[0].n_classes
        confusion = {lam: np.zeros((n, n), np.int64) for lam in self.voxel_lams}
        for room, room_probs in tqdm(list(zip(rooms, probs, strict=True)),
                                     desc="voxel MRF grid", unit="room",
                                     disable=not progress or None):
            ids, coords = mrf.voxelize(room.xyz, vox.voxel_size)
            edges = mrf.voxel_edges(coords, vox.connectivity)
            unary = mrf.unary_from_point_probs(room_probs, ids, cfg.floor,
                                               n_segments=len(coords))
            for lam in self.voxel_lams:
                node = mrf.solve(unary, edges, np.full(len(edges), float(lam)), cfg.method,
                                 max_cycles=cfg.max_cycles).labels
                confusion[lam] += confusion_matrix(room.labels, node[ids], n)
        scores = {lam: segmentation_scores(m) for lam, m in confusion.items()}
        lams = list(self.voxel_lams)
        best = pick_lambda(lams, scores, lambda lam: lam == 0, self.min_gain)
        self.voxel_lam_ = float(best)
        self.search_["voxel_mrf"] = [{"lam": lam, "miou": scores[lam].miou,
                                      "oacc": scores[lam].oacc} for lam in lams]

    def _fit_rules(self, rooms: Sequence[LabeledCloud], labels: list[np.ndarray],
                   truth: list[_RoomTruth], labeler: HybridLabeler,
                   config: PipelineConfig) -> None:
        miner = labeler.rules
        scene_probs = [apply_temperature(p.scene_probs, self.scene_temperature_)
                       for p in self.prepared_]
        counts = [t.class_counts(node) for t, node in zip(truth, labels, strict=True)]
        names = labeler.taxonomy.scenes
        # presence candidates nearest the rules file's own thresholds first (tie-break)
        own_points, own_fraction = miner.presence_min_points, miner.presence_min_fraction
        presence = sorted(
            ((int(m), float(f)) for m in self.presence_min_points
             for f in self.presence_min_fractions),
            key=lambda mf: (abs(np.log(mf[0] / own_points)),
                            abs(np.log((mf[1] + 1e-9) / (own_fraction + 1e-9)))))
        if not presence:
            presence = [(own_points, own_fraction)]
        truth_scenes = [names[room.scene] for room in rooms]
        truth_index = np.array([room.scene for room in rooms])
        probs_matrix = np.stack(scene_probs)
        model_scene = probs_matrix.argmax(axis=1)
        candidates, right, changed = [], [], []
        for m, f in presence:
            rules_config = replace(config, rules=replace(
                config.rules, presence_min_points=m, presence_min_fraction=f))
            present = [presence_rules(miner, rules_config).present_elements(c) for c in counts]
            for delta in sorted(self.deltas):
                corrections = [miner.correct(probs, elements, delta=float(delta))
                               for probs, elements in zip(scene_probs, present, strict=True)]
                right.append([c.scene == t for c, t in zip(corrections, truth_scenes,
                                                            strict=True)])
                changed.append([c.changed for c in corrections])
                candidates.append({"scoring": "rules", "delta": float(delta),
                                   "presence_min_points": m, "presence_min_fraction": f})
        # the likelihood's presence is a fraction of the points alone (rules.detected)
        room_counts = np.stack(counts)
        detected_of = {f: rules.detected(room_counts, f)
                       for f in dict.fromkeys(f for _, f in presence)}
        # a probabilistic scoring whose held-out posterior fits worse than the model's own
        # probabilities (higher log-loss) is overfitted, whatever its accuracy: not chosen
        model_loss = log_loss(probs_matrix, truth_index)
        eligible = [True] * len(candidates)
        for f, present in detected_of.items():
            for weight in self.likelihood_weights:
                scenes, posterior = out_of_fold_likelihood(
                    present, truth_index, probs_matrix, weight, self.rules_folds,
                    miner.element_names_, names)
                right.append(scenes == truth_index)
                changed.append(scenes != model_scene)
                loss = log_loss(posterior, truth_index)
                eligible.append(loss <= model_loss)
                candidates.append({"scoring": "likelihood", "likelihood_weight": weight,
                                   "presence_min_points": None, "presence_min_fraction": f,
                                   "log_loss": loss})
        instances = np.stack([segment_instances(t.segmentation, node, labeler.taxonomy.classes)
                              for t, node in zip(truth, labels, strict=True)])
        for l2 in self.logistic_l2s:
            scenes, posterior = out_of_fold_logistic(
                probs_matrix, room_counts, truth_index, l2, self.rules_folds,
                miner.element_names_, names, instances)
            right.append(scenes == truth_index)
            changed.append(scenes != model_scene)
            loss = log_loss(posterior, truth_index)
            eligible.append(loss <= model_loss)
            candidates.append({"scoring": "logistic", "logistic_l2": l2,
                               "presence_min_points": None, "presence_min_fraction": None,
                               "log_loss": loss})
        right_rules, changed_rules = np.array(right, bool), np.array(changed, bool)
        for candidate, r, c, ok in zip(candidates, right_rules, changed_rules, eligible,
                                       strict=True):
            candidate.update(scene_oacc=float(r.mean()), changed=int(c.sum()), eligible=ok)
        right_model = model_scene == truth_index
        scorings = np.where(eligible, [c["scoring"] for c in candidates], "")
        scoring, right_cv, family_cv = best_scoring(scorings, right_rules, changed_rules,
                                                    self.rules_folds)
        family = np.flatnonzero(scorings == scoring)
        best = int(family[best_rules(right_rules[family], changed_rules[family],
                                     np.ones(len(rooms), bool))])
        cv_gain = float(right_cv.mean() - right_model.mean())
        kept = bool(changed_rules[best].any() and cv_gain >= self.min_gain)
        chosen = candidates[best]
        m, f = chosen["presence_min_points"], chosen["presence_min_fraction"]
        self.rules_ = {"scoring": "rules", "presence_min_points": m, "presence_min_fraction": f,
                       "delta": chosen.get("delta", config.rules.delta)}
        if not kept:  # no scene changes: the correction is off
            self.rules_["delta"] = 0.0
        elif chosen["scoring"] == "likelihood":
            fitted = rules.SceneLikelihood().fit(detected_of[f], truth_index,
                                                 miner.element_names_, names)
            self.rules_.update(scoring="likelihood",
                               likelihood_weight=chosen["likelihood_weight"],
                               detection_rates=fitted.detection_rates_.tolist())
        elif chosen["scoring"] == "logistic":
            fitted = rules.SceneLogistic(l2=chosen["logistic_l2"]).fit(
                probs_matrix, room_counts, truth_index, miner.element_names_, names,
                instances)
            self.rules_.update(scoring="logistic", scene_logistic=fitted.to_dict())
        self.search_["rules"] = candidates
        self.search_["rules_cv"] = {"chosen": dict(chosen), "folds": self.rules_folds,
                                    "scorings": family_cv, "model_log_loss": model_loss,
                                    "scene_oacc_model": float(right_model.mean()),
                                    "scene_oacc_rules": float(right_cv.mean()),
                                    "gain": cv_gain, "kept": kept}
        logger.info("scene correction: %s (val scene oAcc %.4f; %d-fold cross-validated "
                    "%.4f vs the model's %.4f: %s)", chosen, chosen["scene_oacc"],
                    self.rules_folds, right_cv.mean(), right_model.mean(),
                    "kept" if kept else "off")


def out_of_fold_likelihood(present: np.ndarray, scenes: np.ndarray, scene_probs: np.ndarray,
                           weight: float, folds: int, element_names: Sequence[str],
                           scene_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The likelihood scoring's scene for every room, from detection rates fitted on the
    rooms of the other folds (room ``i`` in fold ``i % folds``).

    Parameters
    ----------
    present : (rooms, elements) bool
        Detected elements of each room.
    scenes : (rooms,) int
        True scenes.
    scene_probs : (rooms, scenes) float
        The model's (calibrated) scene probabilities.
    weight : float in [0, 1]
    folds : int >= 2
    element_names, scene_names : sequence of str

    Returns
    -------
    (rooms,) int64
        Corrected scene indices.
    (rooms, scenes) float64
        Their posteriors.
    """
    def fit_predict(train: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model = rules.SceneLikelihood(weight=weight).fit(present[train], scenes[train],
                                                         element_names, scene_names)
        return (model.predict(scene_probs[held], present[held]),
                model.predict_proba(scene_probs[held], present[held]))

    return _out_of_fold(len(scenes), len(scene_names), folds, fit_predict)


def out_of_fold_logistic(scene_probs: np.ndarray, counts: np.ndarray, scenes: np.ndarray,
                         l2: float, folds: int, element_names: Sequence[str],
                         scene_names: Sequence[str],
                         instances: np.ndarray | None = None
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The logistic scoring's scene for every room, from a :class:`rules.SceneLogistic`
    fitted on the rooms of the other folds (room ``i`` in fold ``i % folds``).

    Parameters
    ----------
    scene_probs : (rooms, scenes) float
        The model's (calibrated) scene probabilities.
    counts : (rooms, elements) int
        Points per class in each room's labels.
    scenes : (rooms,) int
        True scenes.
    l2 : float > 0
    folds : int >= 2
    element_names, scene_names : sequence of str
    instances : (rooms, elements) int, optional
        Objects per class in each room's labels.

    Returns
    -------
    (rooms,) int64
        Corrected scene indices.
    (rooms, scenes) float64
        Their posteriors.
    """
    def fit_predict(train: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model = rules.SceneLogistic(l2=l2).fit(
            scene_probs[train], counts[train], scenes[train], element_names, scene_names,
            None if instances is None else instances[train])
        held_instances = None if instances is None else instances[held]
        return (model.predict(scene_probs[held], counts[held], held_instances),
                model.predict_proba(scene_probs[held], counts[held], held_instances))

    return _out_of_fold(len(scenes), len(scene_names), folds, fit_predict)


def _out_of_fold(n_rooms: int, n_scenes: int, folds: int,
                 fit_predict: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Each fold's rooms decided by ``fit_predict(train_mask, held_mask)`` (scenes and
    posteriors)."""
    fold_of_room = np.arange(n_rooms) % folds
    chosen = np.empty(n_rooms, np.int64)
    posterior = np.empty((n_rooms, n_scenes))
    for fold in range(folds):
        held = fold_of_room == fold
        chosen[held], posterior[held] = fit_predict(~held, held)
    return chosen, posterior


def log_loss(scene_probs: np.ndarray, scenes: np.ndarray) -> float:
    """Mean negative log-probability of the true scenes, (rooms, scenes) and (rooms,)."""
    rows = np.arange(len(scenes))
    return float(-np.log(np.clip(scene_probs[rows, scenes], 1e-12, None)).mean())


def best_rules(right: np.ndarray, changed: np.ndarray, rooms: np.ndarray) -> int:
    """Index of the rules candidate with the best scene accuracy on some rooms.

    Parameters
    ----------
    right, changed : (candidates, rooms) bool
        Whether each candidate decides each room's scene right, and whether it changed
        the model's scene there.
    rooms : (rooms,) bool
        The rooms scored.

    Returns
    -------
    int
        The winner; ties go to the fewest changed scenes, then to the earlier candidate.
    """
    score = right[:, rooms].sum(axis=1) * (right.shape[1] + 1) - changed[:, rooms].sum(axis=1)
    return int(np.argmax(score))  # argmax takes the first of equal scores


def best_scoring(scorings: np.ndarray, right: np.ndarray, changed: np.ndarray,
                 folds: int) -> tuple[str, np.ndarray, dict[str, float]]:
    """The scene scoring whose candidates, chosen by :func:`best_rules` on the other
    folds, decide the held-out rooms best (:func:`cross_validated_rules` within each).

    Comparing scorings by their cross-validated choice, not by their best candidate,
    keeps a scoring with many candidates (the likelihood's weights x fractions) from
    winning by the luck of one of them.

    Parameters
    ----------
    scorings : (candidates,) str
        The scoring of each candidate ("rules", "likelihood", "logistic"; "" for a
        candidate that may not be chosen).
    right, changed : (candidates, rooms) bool
        As in :func:`best_rules`.
    folds : int >= 2

    Returns
    -------
    scoring : str
        The winner; ties go to the scoring listed first.
    right_cv : (rooms,) bool
        Its :func:`cross_validated_rules`.
    accuracy : dict
        Cross-validated scene accuracy of every scoring.
    """
    held_out = {name: cross_validated_rules(right[scorings == name], changed[scorings == name],
                                            folds)
                for name in dict.fromkeys(scorings.tolist()) if name}
    accuracy = {name: float(r.mean()) for name, r in held_out.items()}
    winner = max(accuracy, key=accuracy.get)  # the first of equal accuracies
    return winner, held_out[winner], accuracy


def cross_validated_rules(right: np.ndarray, changed: np.ndarray, folds: int) -> np.ndarray:
    """Held-out correctness of the rules' choice: room ``i`` lies in fold ``i % folds``,
    and each fold's rooms are decided by the :func:`best_rules` of the other folds.

    Parameters
    ----------
    right, changed : (candidates, rooms) bool
        As in :func:`best_rules`.
    folds : int >= 2

    Returns
    -------
    (rooms,) bool
        Whether each room's scene is right under the candidate chosen without it.
    """
    fold_of_room = np.arange(right.shape[1]) % folds
    right_cv = np.zeros(right.shape[1], bool)
    for fold in range(folds):
        held = fold_of_room == fold
        right_cv[held] = right[best_rules(right, changed, ~held), held]
    return right_cv


class _RoomTruth:
    """Per-segment truth histograms of one room, to score segment labelings fast."""

    def __init__(self, room: LabeledCloud, prepared: PreparedCloud, n_classes: int,
                 probs: np.ndarray) -> None:
        seg = prepared.grower.segmentation_
        self.segmentation = seg
        self.n_classes = n_classes
        ids, labels = seg.point_segment, room.labels
        inside, labeled = ids >= 0, labels >= 0
        use = inside & labeled
        # hist[v, c]: labeled points of true class c in segment v
        self.hist = np.bincount(ids[use] * n_classes + labels[use],
                                minlength=seg.n_segments * n_classes
                                ).reshape(seg.n_segments, n_classes)
        # points outside every segment keep their own argmax of ``probs`` (as the
        # labeler does)
        self.outside_mask = ~inside
        self.outside_labels = labels[~inside]
        argmax = probs[~inside].argmax(axis=1)
        self.outside = confusion_matrix(self.outside_labels, argmax, n_classes)
        self.sizes = seg.sizes
        self.outside_counts = np.bincount(argmax, minlength=n_classes)

    def decision_units(self, probs: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray]:
        """Log-likelihood rows and truth histograms of the room's decision units: its
        segments (mean log-probabilities), then its labeled points outside every segment."""
        labeled = self.outside_labels >= 0
        point_scores = np.log(np.maximum(probs[self.outside_mask][labeled], floor))
        point_truth = np.eye(self.n_classes, dtype=np.int64)[self.outside_labels[labeled]]
        return (np.concatenate([-segment_unary(probs, self.segmentation, floor), point_scores]),
                np.concatenate([self.hist, point_truth]))

    def segment_confusion(self, node_labels: np.ndarray) -> np.ndarray:
        """Confusion matrix (rows = truth) of the points under a segment labeling."""
        onehot = np.zeros((len(node_labels), self.n_classes), np.int64)
        onehot[np.arange(len(node_labels)), node_labels] = 1
        return self.hist.T @ onehot + self.outside

    def class_counts(self, node_labels: np.ndarray) -> np.ndarray:
        """Points per predicted class (all points) under a segment labeling."""
        return (np.bincount(node_labels, weights=self.sizes, minlength=self.n_classes)
                .astype(np.int64) + self.outside_counts)


def pick_lambda(candidates: Sequence, scores: dict, is_off: Callable[[Any], bool],
                min_gain: float) -> Any:
    """The candidate of best validation mIoU (then oAcc, then the earlier one), or the best
    one with the MRF off when the winner gains less than ``min_gain`` mIoU over it.

    Parameters
    ----------
    candidates : sequence
        Grid entries in grid order (keys of ``scores``).
    scores : dict
        Candidate -> :class:`~hybrid.metrics.SegmentationScores` (``miou``, ``oacc``).
    is_off : callable
        Candidate -> True where its lambda is 0.
    min_gain : float
        mIoU (in [0, 1]) the best candidate must gain over the best one that is off.
    """
    order = list(candidates)

    def rank(key: Any) -> tuple:
        return round(scores[key].miou, 12), round(scores[key].oacc, 12), -order.index(key)

    best = max(order, key=rank)
    off = [key for key in order if is_off(key)]
    if not is_off(best) and off:
        best_off = max(off, key=rank)
        if scores[best].miou - scores[best_off].miou < min_gain:
            return best_off
    return best


def _summary(report: dict) -> dict:
    # the figures a calibration file keeps (no confusion matrices or per-class lists)
    return {"modes": {mode: {k: s[k] for k in ("oacc", "macc", "miou", "micro_f", "macro_f",
                                               "scene_oacc_rules")}
                      for mode, s in report["modes"].items()},
            "scene": report["scene"],
            "ece": {"class": report["calibration"]["ece_class"],
                    "scene": report["calibration"]["ece_scene"],
                    "scene_final": report["calibration"]["ece_scene_final"],
                    "scene_reference": report["calibration"]["ece_scene_reference"]}}


def calibrate(labeler: HybridLabeler, rooms: Sequence[LabeledCloud], **params) -> Calibration:
    """Functional :class:`Calibrator`: the fitted :class:`Calibration` (``params`` are
    :class:`Calibrator`'s)."""
    return Calibrator(**params).fit(labeler, rooms).calibration_
