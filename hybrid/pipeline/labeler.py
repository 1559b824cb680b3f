"""`HybridLabeler`: the hybrid data flow, stage by stage.

cloud -> inference (dual-task PointNet++, V votes, 3-NN interpolation: P (N,C), s (S))
      -> temperatures of the calibration (P and s)
      -> region growing (segments, adjacency, segment normals)
      -> unaries (geometric mean) + Potts/normal pairwise -> alpha-expansion
      -> point labels -> elements present -> rules correct s when top-2 are close.

The four labelings of [DetSMRF] Table 2 share the inference and segmentation stages, so
:meth:`HybridLabeler.label_modes` computes all of them from one pass;
:meth:`HybridLabeler.prepare` and :meth:`HybridLabeler.label_prepared` split that pass so
a calibration can label one inference under many configurations. Region growing needs
nothing from inference, so :meth:`HybridLabeler.prepare` runs the two side by side; a
:class:`RegionGrowingJob` started earlier (e.g. while the model loads) can stand in for
its own.
"""

from __future__ import annotations

import copy
import logging
import os
import threading
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import mrf
import rules
import segmentation
from hybrid.assets import DEFAULT_RULES
from hybrid.calibration.bias import apply_class_bias, check_class_bias
from hybrid.calibration.file import Calibration
from hybrid.calibration.segment_classifier import SegmentClassifier, segment_features
from hybrid.calibration.temperature import apply_temperature
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import Taxonomy
from hybrid.errors import CheckpointError, InputError
from hybrid.pipeline.config import (
    MODES,
    PipelineConfig,
    SegmentationConfig,
    load_pipeline_config,
)
from hybrid.pipeline.result import LabelingResult, MRFSummary

logger = logging.getLogger(__name__)

#: Grey given to the model for clouds without colour (the model was trained with rgb).
NEUTRAL_GREY = 128


#: The calibration's class biases each labeling decides with: the segment labelings'
#: units are segments, the point and voxel labelings' units points.
BIAS_OF_MODE: dict[str, str] = {"point_argmax": "point_class_bias",
                                "segment_argmax": "segment_class_bias",
                                "segment_mrf": "segment_class_bias",
                                "voxel_mrf": "point_class_bias"}
#: The labelings whose units are segments (those a segment classifier decides).
SEGMENT_MODES: tuple[str, ...] = ("segment_argmax", "segment_mrf")


@dataclass
class PreparedCloud:
    """The stages every labeling of one cloud shares.

    Attributes
    ----------
    point_probs : ndarray of shape (n_points, n_classes), float32
        The model's class probabilities, before any temperature.
    scene_probs : ndarray of shape (n_scenes,), float32, or None
        The model's scene probabilities, before any temperature.
    grower : segmentation.RegionGrowing
        The fitted region growing (``grower.segmentation_``, ``grower.params_``).
    timings : dict of str to float
        Seconds of ``inference`` and ``segmentation``, each measured alone, and
        ``prepare``, the wall time of both (less than their sum when they overlap).
    """

    point_probs: np.ndarray
    scene_probs: np.ndarray | None
    grower: segmentation.RegionGrowing
    timings: dict


def segment_unary(probs: np.ndarray, seg: segmentation.Segmentation, floor: float,
                  unary_scale: str = "mean", log_probs: np.ndarray | None = None) -> np.ndarray:
    """Segment data costs (n_segments, n_classes) of the segment MRF (``mrf.unary_scale``).

    ``mean``: [DetSMRF]'s negative log geometric mean, ``Ψ_v`` (every segment weighs the
    same, whatever its size). ``size``: ``Ψ_v · |Ω_v| / mean |Ω|``, i.e. the point-level
    data term ``Σ_{x∈Ω_v} −ln p(y|x)`` over the segment rescaled so that the mean scale
    is 1 and λ keeps its meaning; with ``contact`` edge weights this is the point-level
    Potts energy on the k-NN graph restricted to segment-constant labelings, so large
    segments are hard to flip and small ones follow their neighbours.

    ``log_probs`` (n_segments, n_classes), optional: segment class log-probabilities
    (a :class:`~hybrid.calibration.segment_classifier.SegmentClassifier`'s) used as
    ``-Ψ_v`` in place of the mean over ``probs``.
    """
    unary = (-np.asarray(log_probs, dtype=np.float64) if log_probs is not None
             else mrf.unary_from_point_probs(probs, seg.point_segment, floor,
                                             n_segments=seg.n_segments))
    if unary_scale == "size":
        sizes = seg.sizes.astype(np.float64)
        unary = unary * (sizes / sizes.mean())[:, None]
    return unary


def segment_weights(seg: segmentation.Segmentation, lam: float, eta: float,
                    edge_weights: str) -> np.ndarray:
    """Gated Potts weights ``λ · f_ij · [|<n_i,n_j>| > η]`` of the segment MRF (n_edges,)."""
    return mrf.pairwise_weights(seg.normals, seg.edges, lam, eta, edge_factors(seg, edge_weights))


def edge_factors(seg: segmentation.Segmentation, edge_weights: str) -> np.ndarray | None:
    """Per-edge factors of the segment MRF's pairwise term (``mrf.edge_weights``).

    ``uniform``: None (w_ij = 1); ``contact``: the contact counts; ``contrast``:
    :func:`mrf.contrast_weights` of the contact counts, mean colours and normals. The
    result is the ``contact`` argument of :func:`mrf.pairwise_weights` (mean 1 there).
    """
    if edge_weights == "contact":
        return seg.contact
    if edge_weights == "contrast":
        return mrf.contrast_weights(seg.edges, seg.colors, seg.normals, seg.contact)
    return None


class HybridLabeler:
    """Label indoor point clouds with the hybrid pipeline.

    Parameters
    ----------
    model : torch.nn.Module
        A registry model carrying ``taxonomy`` and ``input_spec`` (as
        :func:`hybrid.engine.checkpoint.load_model` returns it).
    rules : rules.RuleMiner, optional
        Fitted scene-element rules; None turns scene correction off.
    config : PipelineConfig, optional
        Defaults: the papers' values.
    segment_classifier : SegmentClassifier, optional
        A calibration's segment classifier; the segment labelings decide on its class
        log-probabilities while ``config.calibration.segment_classifier`` is true.

    Examples
    --------
    >>> labeler = HybridLabeler.from_files()            # doctest: +SKIP
    >>> result = labeler.label(read_cloud("room.ply"))  # doctest: +SKIP
    >>> result.scene, result.labels.shape               # doctest: +SKIP
    ('office', (200000,))
    """

    def __init__(self, model, rules: rules.RuleMiner | None = None, *,
                 config: PipelineConfig | None = None,
                 segment_classifier: SegmentClassifier | None = None) -> None:
        self.model = model
        self.rules = rules
        self.config = config or PipelineConfig()
        self.taxonomy: Taxonomy = model.taxonomy
        self.segment_classifier = segment_classifier
        if rules is not None:
            check_rules_taxonomy(rules, self.taxonomy)
        if segment_classifier is not None and \
                tuple(segment_classifier.classes) != tuple(self.taxonomy.classes):
            raise InputError("the segment classifier was fitted for the classes "
                             f"{list(segment_classifier.classes)}, the model predicts "
                             f"{list(self.taxonomy.classes)}; refit the calibration")
        try:
            for key in dict.fromkeys(BIAS_OF_MODE.values()):
                check_class_bias(getattr(self.config.calibration, key), self.taxonomy.n_classes,
                                 f"calibration.{key}")
            self.scene_scorer = scene_scorer(self.config, self.taxonomy)
        except ValueError as exc:
            raise InputError(str(exc)) from None

    @classmethod
    def from_files(cls, checkpoint: str | os.PathLike | None = None,
                   rules_path: str | os.PathLike | None = None, *,
                   config: PipelineConfig | None = None) -> HybridLabeler:
        """Load a checkpoint and a rules file; None means the bundled demo ones.

        Without ``config`` the defaults are used with the calibration
        :func:`~hybrid.pipeline.load_pipeline_config` picks (the bundled calibration for
        the bundled model); a given ``config`` is used as it is.
        """
        from hybrid.engine.checkpoint import load_model
        from hybrid.infer import demo_model_path

        config = config or load_pipeline_config(model=checkpoint)
        checkpoint = Path(checkpoint) if checkpoint is not None else demo_model_path()
        if not checkpoint.is_file():
            raise CheckpointError(f"checkpoint {checkpoint} does not exist")
        model = load_model(checkpoint, device=config.inference.device)
        classifier = None  # the segment classifier of the calibration file applied, if any
        source = config.calibration.file
        if config.calibration.segment_classifier and source and Path(source).is_file():
            classifier = Calibration.load(source).classifier()
        miner = None
        if config.rules.enabled:
            path = Path(rules_path) if rules_path is not None else DEFAULT_RULES
            if not path.is_file():
                raise InputError(f"rules file {path} does not exist (or pass rules.enabled=false)")
            miner = rules.RuleMiner.from_file(path)
        return cls(model, miner, config=config, segment_classifier=classifier)

    # --- stages -------------------------------------------------------------------------

    def label(self, cloud: LabeledCloud, on_stage: Callable[[str], None] | None = None, *,
              region_growing: RegionGrowingJob | None = None) -> LabelingResult:
        """Label one cloud with the configured mode; ``on_stage`` and ``region_growing``
        as in :meth:`label_modes`."""
        return self.label_modes(cloud, (self.config.mode,), on_stage,
                                region_growing=region_growing)[self.config.mode]

    def label_modes(self, cloud: LabeledCloud, modes: Iterable[str],
                    on_stage: Callable[[str], None] | None = None, *,
                    region_growing: RegionGrowingJob | None = None
                    ) -> dict[str, LabelingResult]:
        """Label one cloud with several modes, sharing inference and segmentation.

        ``on_stage`` (optional) is called with ``"inference"``, ``"segmentation"`` and
        ``"labeling"`` as each stage starts, e.g. to show progress. ``region_growing``
        as in :meth:`prepare`.
        """
        modes = _check_modes(modes)
        prepared = self.prepare(cloud, on_stage, region_growing=region_growing)
        if on_stage is not None:
            on_stage("labeling")
        return self.label_prepared(cloud, prepared, modes)

    def prepare(self, cloud: LabeledCloud, on_stage: Callable[[str], None] | None = None, *,
                region_growing: RegionGrowingJob | None = None) -> PreparedCloud:
        """Run the shared stages on one cloud: inference and region growing.

        The two are independent: with ``config.concurrent_stages`` (the default) region
        growing runs in a second thread while the model predicts in this one. Its numba
        kernels and k-NN queries release the GIL, as torch's operators do, so the two
        share the cores; the results are the same as one after the other. ``on_stage``
        (optional) is called with ``"inference"`` as the stages start and with
        ``"segmentation"`` when inference is done (what is then waited for).

        ``region_growing`` (optional): a :class:`RegionGrowingJob` of this very cloud
        under this config's segmentation options, started earlier, whose result is used
        instead of growing the regions again. ``hybrid label`` starts one for its first
        input before the model loads, so that the two overlap.

        Raises
        ------
        InputError
            ``region_growing`` was started on another cloud or with other segmentation
            options.
        """
        on_stage = on_stage or (lambda stage: None)
        self._check_cloud(cloud)
        if region_growing is not None:
            if region_growing.cloud is not cloud:
                raise InputError("region_growing was started on another cloud than the one "
                                 "to prepare")
            if region_growing.segmentation != self.config.segmentation:
                raise InputError("region_growing was started with other segmentation "
                                 "options than this labeler's config")
        pending = region_growing
        if pending is None and self.config.concurrent_stages:
            pending = RegionGrowingJob(cloud, self.config)
        try:
            start = time.perf_counter()
            on_stage("inference")
            prediction = self._predict(cloud)
            timings = {"inference": time.perf_counter() - start}
            if prediction.point_probs is None:
                raise CheckpointError("the model's segmentation task is off; the pipeline "
                                      "needs per-point class probabilities")
            on_stage("segmentation")
            if pending is None:
                clock = time.perf_counter()
                grower = fit_region_growing(cloud, self.config)
                timings["segmentation"] = time.perf_counter() - clock
            else:
                grower = pending.result()
                timings["segmentation"] = pending.seconds
            timings["prepare"] = time.perf_counter() - start
        finally:
            if pending is not None:
                pending.join()  # also after an error: no stage is left running
        timings.update({f"segmentation.{k}": v for k, v in grower.timings_.items()})
        return PreparedCloud(prediction.point_probs, prediction.scene_probs, grower, timings)

    def label_prepared(self, cloud: LabeledCloud, prepared: PreparedCloud,
                       modes: Iterable[str]) -> dict[str, LabelingResult]:
        """Label one cloud with several modes from its :meth:`prepare` output.

        The calibration's temperatures and class biases and every other value of this
        labeler's config apply here, so one :class:`PreparedCloud` can be labeled under
        many configs. Each labeling decides on the probabilities biased for it
        (:data:`BIAS_OF_MODE`); the result reports the tempered ones.
        """
        modes = _check_modes(modes)
        cal = self.config.calibration
        point_probs = apply_temperature(prepared.point_probs, cal.class_temperature)
        decision_probs = {key: apply_class_bias(point_probs, getattr(cal, key))
                          for key in {BIAS_OF_MODE[mode] for mode in modes}}
        scene_probs = (None if prepared.scene_probs is None
                       else apply_temperature(prepared.scene_probs, cal.scene_temperature))
        grower, timings = prepared.grower, prepared.timings
        seg = grower.segmentation_
        segment_log_probs = None
        if self.uses_segment_classifier and any(m in SEGMENT_MODES for m in modes):
            clock = time.perf_counter()
            segment_log_probs = self.segment_classifier.log_proba(segment_features(
                cloud.xyz, seg, prepared.point_probs, self.config.mrf.floor))
            timings = {**timings, "segment_classifier": time.perf_counter() - clock}
        results = {}
        for mode in modes:
            stage_times = dict(timings)
            clock = time.perf_counter()
            labels, summary = self._labeling(mode, cloud, decision_probs[BIAS_OF_MODE[mode]],
                                             seg, segment_log_probs)
            stage_times["labeling"] = time.perf_counter() - clock
            clock = time.perf_counter()
            correction = self._correct_scene(scene_probs, labels, seg)
            stage_times["rules"] = time.perf_counter() - clock
            stage_times["total"] = (stage_times["prepare"] + stage_times["labeling"]
                                    + stage_times["rules"]
                                    + stage_times.get("segment_classifier", 0.0))
            results[mode] = LabelingResult(
                labels=labels, segment_ids=seg.point_segment,
                point_probs=point_probs, scene_probs=scene_probs,
                correction=correction, mrf=summary, n_segments=seg.n_segments,
                n_edges=len(seg.edges), timings=stage_times,
                config=replace(self.config, mode=mode), taxonomy=self.taxonomy,
                segmentation_params=grower.params_)
        return results

    def _check_cloud(self, cloud: LabeledCloud) -> None:
        if not isinstance(cloud, LabeledCloud):
            raise InputError(f"label() needs a LabeledCloud, got {type(cloud).__name__}")
        if not cloud.taxonomy.same_labels(self.taxonomy):
            raise InputError(f"cloud {cloud.name!r} uses another taxonomy than the model "
                             f"({len(cloud.taxonomy.classes)} vs {len(self.taxonomy.classes)} "
                             "classes)")
        seg = self.config.segmentation
        if seg.preset not in segmentation.PRESETS:
            raise InputError(f"unknown segmentation preset {seg.preset!r}; choose one of "
                             f"{', '.join(segmentation.PRESETS)}")
        min_points = (seg.k or segmentation.PRESETS[seg.preset]["k"]) + 1
        if len(cloud) < min_points:
            raise InputError(f"cloud {cloud.name!r} has {len(cloud)} points; the pipeline "
                             f"needs at least {min_points} (the region-growing neighbourhood)")

    def _predict(self, cloud: LabeledCloud):
        from hybrid.infer import predict

        if not cloud.has_colors:
            warnings.warn(f"cloud {cloud.name!r} has no colours: the model sees neutral grey "
                          "and region growing runs on normals only", UserWarning, stacklevel=3)
            cloud = replace(cloud, rgb=np.full((len(cloud), 3), NEUTRAL_GREY, np.uint8))
        inf = self.config.inference
        return predict(self.model, cloud, votes=inf.votes, n_points=inf.n_points,
                       batch_size=inf.batch_size, device=inf.device, seed=inf.seed,
                       max_points=inf.max_points, matmul_precision=inf.matmul_precision)

    @property
    def uses_segment_classifier(self) -> bool:
        """Whether the segment labelings decide on the segment classifier's scores."""
        return self.segment_classifier is not None and self.config.calibration.segment_classifier

    def _labeling(self, mode: str, cloud: LabeledCloud, probs: np.ndarray,
                  seg: segmentation.Segmentation, segment_log_probs: np.ndarray | None = None
                  ) -> tuple[np.ndarray, MRFSummary | None]:
        cfg = self.config.mrf
        point_argmax = probs.argmax(axis=1)
        if mode == "point_argmax":
            return point_argmax, None
        if mode == "voxel_mrf":
            vox = mrf.VoxelMRF(**self.config.voxel_mrf_params()).fit(probs, cloud.xyz)
            return vox.point_labels_, MRFSummary.from_result(vox.result_, len(vox.coords_),
                                                             len(vox.edges_))
        if mode == "segment_argmax":
            unary = segment_unary(probs, seg, cfg.floor, log_probs=segment_log_probs)
            segment_labels = unary.argmin(axis=1)[seg.point_segment]
            summary = None
        else:
            unary = segment_unary(probs, seg, cfg.floor, cfg.unary_scale, segment_log_probs)
            result = mrf.solve(unary, seg.edges,
                               segment_weights(seg, cfg.lam, cfg.eta, cfg.edge_weights),
                               cfg.method, max_cycles=cfg.max_cycles)
            segment_labels = result.labels[seg.point_segment]
            summary = MRFSummary.from_result(result, seg.n_segments, len(seg.edges))
        # points the sparse filter removed have no segment: they keep their own argmax
        return np.where(seg.point_segment >= 0, segment_labels, point_argmax), summary

    def detected_elements(self, labels: np.ndarray) -> np.ndarray:
        """(n_classes,) bool: the classes the likelihood scoring counts as detected in
        ``labels`` ((n_points,) int, -1 = unlabeled), those with at least the presence
        fraction of the points (the config's, else the rules file's; :func:`rules.detected`).
        Needs rules."""
        counts = np.bincount(labels[labels >= 0], minlength=self.taxonomy.n_classes)
        fraction = presence_rules(self.rules, self.config).presence_min_fraction
        return rules.detected(counts, fraction)

    def _correct_scene(self, scene_probs: np.ndarray | None, labels: np.ndarray,
                       seg: segmentation.Segmentation) -> rules.Correction | None:
        if scene_probs is None or self.rules is None or not self.config.rules.enabled:
            return None
        counts = np.bincount(labels[labels >= 0], minlength=self.taxonomy.n_classes)
        if isinstance(self.scene_scorer, rules.SceneLogistic):
            instances = None
            if self.scene_scorer.uses_instances_:
                instances = segment_instances(seg, majority_segment_labels(
                    seg, labels, self.taxonomy.n_classes), self.taxonomy.classes)
            return self.scene_scorer.correct(scene_probs, counts, instances)
        if self.scene_scorer is not None:
            return self.scene_scorer.correct(scene_probs, self.detected_elements(labels))
        return self.rules.correct(scene_probs,
                                  presence_rules(self.rules, self.config).present_elements(counts),
                                  delta=self.config.rules.delta)


#: Objects smaller than this fraction of the segmented points are not counted by
#: :func:`segment_instances` (stray fragments of a class).
INSTANCE_MIN_FRACTION = 0.001
#: The classes whose objects :func:`segment_instances` counts: furniture and boards,
#: discrete things. Walls, floors, ceilings, beams, openings and ``other`` clutter break
#: into groups whose number follows the segmentation (density, noise) more than the room:
#: at 50k points the fresh rooms showed 13.5 ``other`` groups where the 20k-point
#: validation rooms showed 10.5.
COUNTED_OBJECTS = ("board", "bed", "chair", "table", "bookshelf", "pillow", "cushion", "sofa")


def segment_instances(seg: segmentation.Segmentation, segment_labels: np.ndarray,
                      classes: tuple[str, ...]) -> np.ndarray:
    """(n_classes,) int64: objects per class of a segment labeling
    (:func:`segmentation.count_instances`; groups of at least
    :data:`INSTANCE_MIN_FRACTION` of the segmented points), 0 for the classes outside
    :data:`COUNTED_OBJECTS`."""
    min_points = max(1, int(np.ceil(INSTANCE_MIN_FRACTION * seg.sizes.sum())))
    counts = segmentation.count_instances(segment_labels, seg.edges, seg.sizes, len(classes),
                                          min_points)
    return np.where(np.isin(classes, COUNTED_OBJECTS), counts, 0)


def majority_segment_labels(seg: segmentation.Segmentation, labels: np.ndarray,
                            n_classes: int) -> np.ndarray:
    """(n_segments,) int64: the most frequent of ``labels`` ((n_points,) int, -1 =
    unlabeled) in each segment (the segment's own label under the segment labelings)."""
    use = (seg.point_segment >= 0) & (labels >= 0)
    votes = np.bincount(seg.point_segment[use] * n_classes + labels[use],
                        minlength=seg.n_segments * n_classes)
    return votes.reshape(seg.n_segments, n_classes).argmax(axis=1)


def fit_region_growing(cloud: LabeledCloud,
                       config: PipelineConfig) -> segmentation.RegionGrowing:
    """Region growing of ``cloud`` with ``config``'s segmentation options (colour only
    when the cloud has colours; the input's normals if ``use_input_normals``)."""
    params = config.region_growing_params()
    params["use_color"] = params["use_color"] and cloud.has_colors
    grower = segmentation.RegionGrowing(**params)
    normals = cloud.normals if config.segmentation.use_input_normals else None
    return grower.fit(cloud.xyz, cloud.rgb if params["use_color"] else None, normals)


class RegionGrowingJob:
    """:func:`fit_region_growing` of one cloud in a thread of its own, started at once.

    :meth:`HybridLabeler.prepare` starts one beside inference, and takes one started
    earlier (``region_growing=``). The thread ends with the fit: under OpenMP's default
    wait policy an idle thread left waiting (a pool's) was measured to slow torch's CPU
    inference by 20-30 %.

    Parameters
    ----------
    cloud : LabeledCloud
    config : PipelineConfig
        Its ``segmentation`` section is what is used (copied at the start).

    Examples
    --------
    >>> from hybrid.data.synthetic import generate_room
    >>> room = generate_room("office", 0, points=3000)
    >>> job = RegionGrowingJob(room, PipelineConfig())
    >>> job.result().segmentation_.n_points
    3000
    """

    def __init__(self, cloud: LabeledCloud, config: PipelineConfig) -> None:
        self._cloud, self._config = cloud, copy.deepcopy(config)
        #: seconds the fit took, once done
        self.seconds: float | None = None
        self._grower: segmentation.RegionGrowing | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="hybrid-segmentation")
        self._thread.start()

    @property
    def cloud(self) -> LabeledCloud:
        """The cloud whose regions are grown."""
        return self._cloud

    @property
    def segmentation(self) -> SegmentationConfig:
        """The segmentation options used."""
        return self._config.segmentation

    def _run(self) -> None:
        clock = time.perf_counter()
        try:
            self._grower = fit_region_growing(self._cloud, self._config)
        except BaseException as exc:  # raised again by result(), in the caller's thread
            self._error = exc
        self.seconds = time.perf_counter() - clock

    def join(self) -> None:
        """Wait until the fit is done (or failed)."""
        self._thread.join()

    def result(self) -> segmentation.RegionGrowing:
        """The fitted region growing; raises the fit's error, if any."""
        self.join()
        if self._error is not None:
            raise self._error
        return self._grower


def _check_modes(modes: Iterable[str]) -> tuple[str, ...]:
    modes = tuple(modes)
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise InputError(f"unknown mode(s) {unknown}; choose from {', '.join(MODES)}")
    return modes


def presence_rules(miner: rules.RuleMiner, config: PipelineConfig) -> rules.RuleMiner:
    """``miner``, or a copy with the presence thresholds ``config.rules`` overrides."""
    params = {key: value for key in ("presence_min_points", "presence_min_fraction")
              if (value := getattr(config.rules, key)) is not None}
    return copy.copy(miner).set_params(**params) if params else miner


def scene_scorer(config: PipelineConfig, taxonomy: Taxonomy
                 ) -> rules.SceneLikelihood | rules.SceneLogistic | None:
    """The fitted scene scoring of ``config.rules`` over ``taxonomy`` (likelihood or
    logistic), or None under the rules' own scoring.

    Raises
    ------
    ValueError
        ``rules.detection_rates`` or ``rules.scene_logistic`` of other shapes than the
        taxonomy's scenes and classes.
    """
    try:
        if config.rules.scoring == "likelihood":
            return rules.SceneLikelihood.from_rates(config.rules.detection_rates,
                                                    taxonomy.classes, taxonomy.scenes,
                                                    weight=config.rules.likelihood_weight)
        if config.rules.scoring == "logistic":
            return rules.SceneLogistic.from_dict(config.rules.scene_logistic, taxonomy.classes,
                                                 taxonomy.scenes)
    except ValueError as exc:
        raise ValueError(f"rules.{exc}") from None
    return None


def check_rules_taxonomy(miner: rules.RuleMiner, taxonomy: Taxonomy) -> None:
    """Refuse rules mined over another label space than the model's."""
    if (tuple(miner.element_names_) != tuple(taxonomy.classes)
            or tuple(miner.scene_names_) != tuple(taxonomy.scenes)):
        raise CheckpointError(
            "the rules file's taxonomy does not match the model's: rules have classes "
            f"{list(miner.element_names_)[:4]}... and scenes {list(miner.scene_names_)}, the "
            f"model {list(taxonomy.classes)[:4]}... and {list(taxonomy.scenes)}; mine rules "
            "for this model with `hybrid rules mine`"
        )

