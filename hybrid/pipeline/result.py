"""What :class:`hybrid.pipeline.HybridLabeler` returns, and its JSON report.

The report's layout is versioned (``REPORT_SCHEMA``) and tested; change the version when
a key changes meaning or disappears.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import mrf
import rules
from hybrid.config import config_to_dict
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import Taxonomy
from hybrid.metrics import confusion_matrix, segmentation_scores
from hybrid.pipeline.config import MODES, PipelineConfig

REPORT_SCHEMA = "hybrid-label-report/1"


@dataclass(frozen=True)
class MRFSummary:
    """Energies of one MRF solve: the initial labeling (the unary argmin, i.e. the segment
    or voxel argmax), after each cycle, and the final one."""

    initial_energy: float
    final_energy: float
    history: tuple[float, ...]
    cycles: int
    nodes: int
    edges: int
    method: str
    time: float

    @classmethod
    def from_result(cls, result: mrf.MRFResult, nodes: int, edges: int) -> MRFSummary:
        return cls(initial_energy=float(result.history[0]), final_energy=float(result.energy),
                   history=tuple(float(e) for e in result.history), cycles=result.iterations,
                   nodes=nodes, edges=edges, method=result.method, time=result.time)


@dataclass
class LabelingResult:
    """The labeling of one cloud.

    Attributes
    ----------
    labels : ndarray of shape (n_points,), int64
        Final class per point (every point labeled).
    segment_ids : ndarray of shape (n_points,), int64
        Region-growing segment per point; -1 for points the sparse filter removed.
    point_probs : ndarray of shape (n_points, n_classes), float32
        The model's interpolated class probabilities.
    scene_probs : ndarray of shape (n_scenes,), float32, or None
        The model's scene probabilities (None when its scene task is off).
    correction : rules.Correction or None
        The rules' decision (None when rules are off).
    mrf : MRFSummary or None
        Energies of the MRF modes (None for the argmax modes).
    n_segments, n_edges : int
        Size of the segment graph.
    timings : dict of str to float
        Seconds per stage: ``inference`` and ``segmentation`` (each alone; they run
        side by side, :meth:`HybridLabeler.prepare`), ``prepare`` (both, wall time),
        ``labeling``, ``rules``, and ``total``, the wall time of all of them.
    config : PipelineConfig
    taxonomy : Taxonomy
    segmentation_params : dict
        Region-growing parameters as resolved (preset and derived radii).
    """

    labels: np.ndarray
    segment_ids: np.ndarray
    point_probs: np.ndarray
    scene_probs: np.ndarray | None
    correction: rules.Correction | None
    mrf: MRFSummary | None
    n_segments: int
    n_edges: int
    timings: dict
    config: PipelineConfig
    taxonomy: Taxonomy
    segmentation_params: dict

    @property
    def model_scene(self) -> str | None:
        """The model's scene (argmax of ``scene_probs``)."""
        if self.scene_probs is None:
            return None
        return self.taxonomy.scenes[int(np.argmax(self.scene_probs))]

    @property
    def scene(self) -> str | None:
        """The final scene: the rules' choice when they ran, else the model's."""
        return self.correction.scene if self.correction is not None else self.model_scene

    def confusion(self, truth: np.ndarray) -> np.ndarray:
        """Confusion matrix (rows = ``truth``, -1 ignored) of ``labels``, (C, C) int64."""
        return confusion_matrix(truth, self.labels, self.taxonomy.n_classes)

    def to_report(self, cloud: LabeledCloud, source: str | None = None) -> dict:
        """The JSON report (layout :data:`REPORT_SCHEMA`)."""
        n = len(self.labels)
        counts = np.bincount(self.labels, minlength=self.taxonomy.n_classes)
        classes = [{"name": name, "index": i, "points": int(counts[i]),
                    "fraction": float(counts[i] / n), "color": list(self.taxonomy.colors[i])}
                   for i, name in enumerate(self.taxonomy.classes)]
        confidence = self.point_probs.max(axis=1)
        report = {
            "schema": REPORT_SCHEMA,
            "input": {"name": cloud.name, "path": source, "points": n,
                      "has_colors": cloud.has_colors, "has_labels": cloud.has_labels,
                      # world = origin + local xyz, metres (georeferenced inputs)
                      "origin": [float(v) for v in cloud.origin]},
            "scene": self._scene_report(),
            "classes": classes,
            "model": {"mean_confidence": float(confidence.mean()),
                      "low_confidence_fraction": float((confidence < 0.5).mean()),
                      "mean_class_probability": dict(zip(
                          self.taxonomy.classes,
                          self.point_probs.mean(axis=0).astype(float).tolist(), strict=True))},
            "segments": {"count": self.n_segments, "edges": self.n_edges,
                         "unassigned_points": int((self.segment_ids < 0).sum()),
                         "params": self.segmentation_params},
            "mrf": None if self.mrf is None else {
                "method": self.mrf.method, "initial_energy": self.mrf.initial_energy,
                "final_energy": self.mrf.final_energy, "cycles": self.mrf.cycles,
                "nodes": self.mrf.nodes, "edges": self.mrf.edges, "time": self.mrf.time,
                "history": list(self.mrf.history)},
            "timings": {k: float(v) for k, v in self.timings.items()},
            "metrics": None,
            "config": {**config_to_dict(self.config), "mode_description": MODES[self.config.mode]},
        }
        if cloud.has_labels:
            cm = self.confusion(cloud.labels)
            scores = segmentation_scores(cm, self.taxonomy.classes)
            report["metrics"] = {
                "oacc": scores.oacc, "macc": scores.macc, "miou": scores.miou,
                "micro_f": scores.micro_f, "macro_f": scores.macro_f,
                "iou": {c: (None if np.isnan(v) else float(v))
                        for c, v in zip(self.taxonomy.classes, scores.iou, strict=True)},
                "class_names": list(self.taxonomy.classes),
                "confusion": cm.tolist()}
            if cloud.scene >= 0:
                report["metrics"]["scene_truth"] = cloud.scene_name
        return report

    def _scene_report(self) -> dict | None:
        if self.scene_probs is None:
            return None
        probs = dict(zip(self.taxonomy.scenes, self.scene_probs.astype(float).tolist(),
                         strict=True))
        c = self.correction
        return {"predicted": self.model_scene, "corrected": self.scene,
                "changed": bool(c.changed) if c else False, "probabilities": probs,
                "rules_enabled": c is not None,
                "candidates": list(c.candidates) if c else [self.model_scene],
                "margin": (float(c.margin) if c and np.isfinite(c.margin) else None),
                "delta": c.delta if c and c.scoring == "rules" else None,
                "scoring": c.scoring if c else None,
                "posterior": (dict(zip(self.taxonomy.scenes, c.posterior, strict=True))
                              if c and c.posterior else None),
                "explanation": c.explanation if c else "rules are off: the model's answer stands",
                "rules_fired": [_rule_dict(r) for r in c.fired] if c else []}


def _rule_dict(rule: rules.Rule) -> dict:
    return {"antecedents": sorted(rule.antecedent), "scene": rule.scene,
            "support": float(rule.support), "confidence": float(rule.confidence),
            "lift": float(rule.lift)}
