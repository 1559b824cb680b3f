"""`HybridLabeler`: the hybrid data flow, stage by stage.

cloud -> inference (dual-task PointNet++, V votes, 3-NN interpolation: P (N,C), s (S))
      -> region growing (segments, adjacency, segment normals)
      -> unaries (geometric mean) + Potts/normal pairwise -> alpha-expansion
      -> point labels -> elements present -> rules correct s when top-2 are close.

The four labelings of [DetSMRF] Table 2 share the inference and segmentation stages, so
:meth:`HybridLabeler.label_modes` computes all of them from one pass.
"""

from __future__ import annotations

import logging
import os
import time
import warnings
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import numpy as np

import mrf
import rules
import segmentation
from hybrid.assets import DEFAULT_RULES
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import Taxonomy
from hybrid.errors import CheckpointError, InputError
from hybrid.pipeline.config import MODES, PipelineConfig
from hybrid.pipeline.result import LabelingResult, MRFSummary

logger = logging.getLogger(__name__)

#: Grey given to the model for clouds without colour (the model was trained with rgb).
NEUTRAL_GREY = 128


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

    Examples
    --------
    >>> labeler = HybridLabeler.from_files()            # doctest: +SKIP
    >>> result = labeler.label(read_cloud("room.ply"))  # doctest: +SKIP
    >>> result.scene, result.labels.shape               # doctest: +SKIP
    ('office', (200000,))
    """

    def __init__(self, model, rules: rules.RuleMiner | None = None, *,
                 config: PipelineConfig | None = None) -> None:
        self.model = model
        self.rules = rules
        self.config = config or PipelineConfig()
        self.taxonomy: Taxonomy = model.taxonomy
        if rules is not None:
            check_rules_taxonomy(rules, self.taxonomy)

    @classmethod
    def from_files(cls, checkpoint: str | os.PathLike | None = None,
                   rules_path: str | os.PathLike | None = None, *,
                   config: PipelineConfig | None = None) -> HybridLabeler:
        """Load a checkpoint and a rules file; None means the bundled demo ones."""
        from hybrid.engine.checkpoint import load_model
        from hybrid.infer import demo_model_path

        config = config or PipelineConfig()
        checkpoint = Path(checkpoint) if checkpoint is not None else demo_model_path()
        if not checkpoint.is_file():
            raise CheckpointError(f"checkpoint {checkpoint} does not exist")
        model = load_model(checkpoint, device=config.inference.device)
        miner = None
        if config.rules.enabled:
            path = Path(rules_path) if rules_path is not None else DEFAULT_RULES
            if not path.is_file():
                raise InputError(f"rules file {path} does not exist (or pass rules.enabled=false)")
            miner = rules.RuleMiner.from_file(path)
        return cls(model, miner, config=config)

    # --- stages -------------------------------------------------------------------------

    def label(self, cloud: LabeledCloud) -> LabelingResult:
        """Label one cloud with the configured mode."""
        return self.label_modes(cloud, (self.config.mode,))[self.config.mode]

    def label_modes(self, cloud: LabeledCloud, modes: Iterable[str]) -> dict[str, LabelingResult]:
        """Label one cloud with several modes, sharing inference and segmentation."""
        modes = tuple(modes)
        unknown = [m for m in modes if m not in MODES]
        if unknown:
            raise InputError(f"unknown mode(s) {unknown}; choose from {', '.join(MODES)}")
        self._check_cloud(cloud)
        timings: dict[str, float] = {}
        clock = time.perf_counter()
        prediction = self._predict(cloud)
        timings["inference"] = time.perf_counter() - clock
        if prediction.point_probs is None:
            raise CheckpointError("the model's segmentation task is off; the pipeline needs "
                                  "per-point class probabilities")
        clock = time.perf_counter()
        grower = self._segment(cloud)
        seg = grower.segmentation_
        timings["segmentation"] = time.perf_counter() - clock
        timings.update({f"segmentation.{k}": v for k, v in grower.timings_.items()})

        results = {}
        for mode in modes:
            stage_times = dict(timings)
            clock = time.perf_counter()
            labels, summary = self._labeling(mode, cloud, prediction.point_probs, seg)
            stage_times["labeling"] = time.perf_counter() - clock
            clock = time.perf_counter()
            correction = self._correct_scene(prediction.scene_probs, labels)
            stage_times["rules"] = time.perf_counter() - clock
            stage_times["total"] = (stage_times["inference"] + stage_times["segmentation"]
                                    + stage_times["labeling"] + stage_times["rules"])
            results[mode] = LabelingResult(
                labels=labels, segment_ids=seg.point_segment,
                point_probs=prediction.point_probs, scene_probs=prediction.scene_probs,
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

    def _segment(self, cloud: LabeledCloud) -> segmentation.RegionGrowing:
        params = self.config.region_growing_params()
        params["use_color"] = params["use_color"] and cloud.has_colors
        grower = segmentation.RegionGrowing(**params)
        normals = cloud.normals if self.config.segmentation.use_input_normals else None
        return grower.fit(cloud.xyz, cloud.rgb if params["use_color"] else None, normals)

    def _labeling(self, mode: str, cloud: LabeledCloud, probs: np.ndarray,
                  seg: segmentation.Segmentation) -> tuple[np.ndarray, MRFSummary | None]:
        cfg = self.config.mrf
        point_argmax = probs.argmax(axis=1)
        if mode == "point_argmax":
            return point_argmax, None
        if mode == "voxel_mrf":
            vox = mrf.VoxelMRF(**self.config.voxel_mrf_params()).fit(probs, cloud.xyz)
            return vox.point_labels_, MRFSummary.from_result(vox.result_, len(vox.coords_),
                                                             len(vox.edges_))
        if mode == "segment_argmax":
            unary = mrf.unary_from_point_probs(probs, seg.point_segment, cfg.floor,
                                               n_segments=seg.n_segments)
            segment_labels = unary.argmin(axis=1)[seg.point_segment]
            summary = None
        else:
            contact = seg.contact if cfg.edge_weights == "contact" else None
            model = mrf.SegmentMRF(**self.config.segment_mrf_params())
            model.fit(probs, seg.point_segment, seg.edges, seg.normals, contact)
            segment_labels = model.point_labels_
            summary = MRFSummary.from_result(model.result_, seg.n_segments, len(seg.edges))
        # points the sparse filter removed have no segment: they keep their own argmax
        return np.where(seg.point_segment >= 0, segment_labels, point_argmax), summary

    def _correct_scene(self, scene_probs: np.ndarray | None,
                       labels: np.ndarray) -> rules.Correction | None:
        if scene_probs is None or self.rules is None or not self.config.rules.enabled:
            return None
        counts = np.bincount(labels[labels >= 0], minlength=self.taxonomy.num_classes)
        present = self.rules.present_elements(counts)
        return self.rules.correct(scene_probs, present, delta=self.config.rules.delta)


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

