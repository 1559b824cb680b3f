"""HybridLabeler end to end on small synthetic rooms (untrained model: the assertions
are about the pipeline's contracts, not accuracy)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import mrf
import segmentation
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import Taxonomy
from hybrid.errors import CheckpointError, InputError
from hybrid.pipeline import (
    MODES,
    REPORT_SCHEMA,
    HybridLabeler,
    PipelineConfig,
    RegionGrowingJob,
    fit_region_growing,
)
from hybrid.pipeline import labeler as labeler_module

from .conftest import small_config

REPORT_KEYS = {"schema", "input", "scene", "classes", "model", "segments", "mrf", "timings",
               "metrics", "config"}


def test_all_modes_label_every_point(labeler, room):
    results = labeler.label_modes(room, MODES)
    assert set(results) == set(MODES)
    for mode, result in results.items():
        assert result.labels.shape == (len(room),)
        assert result.labels.min() >= 0 and result.labels.max() < 15
        assert result.config.mode == mode
    # the argmax modes follow their definitions exactly
    probs = results["point_argmax"].point_probs
    np.testing.assert_array_equal(results["point_argmax"].labels, probs.argmax(1))
    seg = results["segment_argmax"].segment_ids
    unary = mrf.unary_from_point_probs(probs, seg, 1e-6, n_segments=seg.max() + 1)
    expected = np.where(seg >= 0, unary.argmin(1)[seg], probs.argmax(1))
    np.testing.assert_array_equal(results["segment_argmax"].labels, expected)


def test_mrf_energy_not_above_segment_argmax(labeler, room):
    results = labeler.label_modes(room, ["segment_argmax", "segment_mrf"])
    summary = results["segment_mrf"].mrf
    assert summary.final_energy <= summary.initial_energy + 1e-9
    assert list(summary.history) == sorted(summary.history, reverse=True)
    # the initial energy is the energy of the segment argmax labeling, recomputed here
    probs = results["segment_mrf"].point_probs
    seg = results["segment_mrf"].segment_ids
    n = seg.max() + 1
    unary = mrf.unary_from_point_probs(probs, seg, 1e-6, n_segments=n)
    rg = fit_region_growing(room, labeler.config).segmentation_
    weights = mrf.pairwise_weights(rg.normals, rg.edges, 0.5, 0.8)
    assert mrf.energy(unary.argmin(1), unary, rg.edges, weights) == pytest.approx(
        summary.initial_energy)


def test_huge_lambda_cuts_no_gated_edge(checkpoint, rules_file, room):
    # the optimum cuts nothing (unaries are at most -ln(1e-6) per segment), and expansion is
    # within 2x of it, so no edge that passes the normal gate may be cut
    config = small_config()
    config.mrf.lam = 1e6
    labeler = HybridLabeler.from_files(checkpoint, rules_file, config=config)
    result = labeler.label(room)
    rg = fit_region_growing(room, labeler.config).segmentation_
    weights = mrf.pairwise_weights(rg.normals, rg.edges, 1e6, 0.8)
    seg_labels = np.full(rg.n_segments, -1)
    seg_labels[result.segment_ids[result.segment_ids >= 0]] = result.labels[result.segment_ids >= 0]
    gated = rg.edges[weights > 0]
    assert len(gated) > 0
    np.testing.assert_array_equal(seg_labels[gated[:, 0]], seg_labels[gated[:, 1]])


def test_report_schema_is_stable(labeler, room):
    result = labeler.label(room)
    report = json.loads(json.dumps(result.to_report(room, "room.ply")))
    assert set(report) == REPORT_KEYS
    assert report["schema"] == REPORT_SCHEMA
    assert set(report["scene"]) == {"predicted", "corrected", "changed", "probabilities",
                                    "rules_enabled", "candidates", "margin", "delta",
                                    "explanation", "rules_fired", "scoring", "posterior"}
    assert set(report["mrf"]) == {"method", "initial_energy", "final_energy", "cycles",
                                  "nodes", "edges", "time", "history"}
    assert set(report["metrics"]) >= {"oacc", "macc", "miou", "iou", "confusion", "class_names"}
    assert sum(c["points"] for c in report["classes"]) == len(room)
    confusion = np.array(report["metrics"]["confusion"])
    assert confusion.sum() == (room.labels >= 0).sum()
    assert report["metrics"]["oacc"] == pytest.approx(np.trace(confusion) / confusion.sum())
    assert abs(sum(report["scene"]["probabilities"].values()) - 1) < 1e-4
    assert report["config"]["mrf"]["lam"] == 0.5 and report["config"]["mrf"]["eta"] == 0.8
    assert {"inference", "segmentation", "labeling", "rules", "total"} <= set(report["timings"])


def test_rules_off_keeps_model_scene(checkpoint, rules_file, room):
    config = small_config()
    config.rules.enabled = False
    result = HybridLabeler.from_files(checkpoint, rules_file, config=config).label(room)
    assert result.correction is None
    assert result.scene == result.model_scene
    assert result.to_report(room)["scene"]["rules_enabled"] is False


def test_no_colours_warns_and_still_labels(labeler, room):
    grey = replace(room, rgb=None)
    with pytest.warns(UserWarning, match="no colours"):
        result = labeler.label(grey)
    assert result.labels.shape == (len(room),)


def test_too_small_cloud_is_rejected(labeler):
    tiny = LabeledCloud(np.random.default_rng(0).random((5, 3)), rgb=np.zeros((5, 3)))
    with pytest.raises(InputError, match="needs at least"):
        labeler.label(tiny)


def test_rules_with_another_taxonomy_are_refused(checkpoint, tmp_path):
    import rules

    other = Taxonomy(classes=("a", "b"), scenes=("x", "y"), colors=((0, 0, 0), (1, 1, 1)))
    miner = rules.RuleMiner(min_support=0.1).fit([[5, 0], [0, 5]], [0, 1], other.classes,
                                                 other.scenes)
    path = miner.to_file(tmp_path / "other.json")
    with pytest.raises(CheckpointError, match="taxonomy does not match"):
        HybridLabeler.from_files(checkpoint, path, config=small_config())


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="unknown mode 'bogus'"):
        PipelineConfig(mode="bogus")


def test_missing_checkpoint(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        HybridLabeler.from_files(tmp_path / "nope.pt")


def test_concurrent_stages_give_the_sequential_results(checkpoint, rules_file, room):
    together = HybridLabeler.from_files(checkpoint, rules_file, config=small_config())
    apart = HybridLabeler.from_files(checkpoint, rules_file,
                                     config=small_config(concurrent_stages=False))
    stages_seen: list[str] = []
    a = together.prepare(room, on_stage=stages_seen.append)
    b = apart.prepare(room)
    assert stages_seen == ["inference", "segmentation"]
    np.testing.assert_array_equal(a.point_probs, b.point_probs)
    np.testing.assert_array_equal(a.scene_probs, b.scene_probs)
    np.testing.assert_array_equal(a.grower.segmentation_.point_segment,
                                  b.grower.segmentation_.point_segment)
    np.testing.assert_array_equal(a.grower.segmentation_.edges, b.grower.segmentation_.edges)
    for prepared in (a, b):
        t = prepared.timings
        # prepare is the wall time of both stages: at least the longer, at most their sum
        assert max(t["inference"], t["segmentation"]) <= t["prepare"] + 1e-6
        assert t["prepare"] <= t["inference"] + t["segmentation"] + 0.05
    result = together.label(room)
    t = result.timings
    assert t["total"] == pytest.approx(t["prepare"] + t["labeling"] + t["rules"])


def test_region_growing_error_reaches_the_caller(labeler, room, monkeypatch):
    def fail(cloud, config):
        raise InputError("region growing failed")

    monkeypatch.setattr(labeler_module, "fit_region_growing", fail)
    with pytest.raises(InputError, match="region growing failed"):
        labeler.prepare(room)


def test_inference_error_leaves_no_stage_running(labeler, room, monkeypatch):
    import threading
    import time

    finished = []

    def slow_segment(cloud, config):
        time.sleep(0.3)
        finished.append(True)

    def fail(cloud):
        raise CheckpointError("inference failed")

    monkeypatch.setattr(labeler_module, "fit_region_growing", slow_segment)
    monkeypatch.setattr(labeler, "_predict", fail)
    with pytest.raises(CheckpointError, match="inference failed"):
        labeler.prepare(room)
    assert finished == [True]
    assert not [t for t in threading.enumerate() if t.name == "hybrid-segmentation"]


def test_a_job_started_earlier_gives_the_same_results(checkpoint, rules_file, room):
    labeler = HybridLabeler.from_files(checkpoint, rules_file, config=small_config())
    job = RegionGrowingJob(room, labeler.config)
    early = labeler.label(room, region_growing=job)
    plain = labeler.label(room)
    np.testing.assert_array_equal(early.labels, plain.labels)
    np.testing.assert_array_equal(early.segment_ids, plain.segment_ids)
    np.testing.assert_array_equal(early.point_probs, plain.point_probs)
    assert early.timings["segmentation"] == job.seconds and job.cloud is room


def test_a_job_of_another_cloud_or_other_options_is_refused(checkpoint, rules_file, room):
    labeler = HybridLabeler.from_files(checkpoint, rules_file, config=small_config())
    copy = replace(room)  # equal points, another cloud
    with pytest.raises(InputError, match="started on another cloud"):
        labeler.prepare(room, region_growing=RegionGrowingJob(copy, labeler.config))
    other = small_config()
    other.segmentation.theta_deg = 12.0
    with pytest.raises(InputError, match="other segmentation options"):
        labeler.prepare(room, region_growing=RegionGrowingJob(room, other))


def test_a_job_copies_the_options_it_starts_with(room):
    config = PipelineConfig()
    config.segmentation.theta_deg = 10.0
    job = RegionGrowingJob(room, config)
    config.segmentation.theta_deg = 3.0  # changed after the start: not what the job uses
    assert job.segmentation.theta_deg == 10.0
    assert job.result().params_["theta_deg"] == 10.0


def test_an_earlier_jobs_error_reaches_the_caller(labeler, room, monkeypatch):
    def fail(cloud, config):
        raise InputError("region growing failed")

    monkeypatch.setattr(labeler_module, "fit_region_growing", fail)
    job = RegionGrowingJob(room, labeler.config)
    with pytest.raises(InputError, match="region growing failed"):
        labeler.prepare(room, region_growing=job)


def test_concurrent_stages_must_be_a_bool():
    with pytest.raises(TypeError, match="concurrent_stages"):
        PipelineConfig(concurrent_stages="yes")


def test_likelihood_scoring_weighs_every_scene_by_the_detected_elements(checkpoint, rules_file,
                                                                        labeler, room):
    import rules

    plain = labeler.label(room)
    # detected: at least the rules file's presence fraction of the points, whatever their count
    present = rules.detected(np.bincount(plain.labels, minlength=15),
                             labeler.rules.presence_min_fraction)
    np.testing.assert_array_equal(labeler.detected_elements(plain.labels), present)
    scenes, classes = labeler.taxonomy.scenes, labeler.taxonomy.classes
    # the detected elements are near-certain in parlors and near-impossible elsewhere
    target = scenes.index("parlor")
    rates = np.where(present, 0.001, 0.999)[None].repeat(6, 0)
    rates[target] = 1 - rates[target]
    config = small_config()
    config.rules = replace(config.rules, scoring="likelihood", likelihood_weight=0.5,
                           detection_rates=rates.tolist())
    result = HybridLabeler.from_files(checkpoint, rules_file, config=config).label(room)
    np.testing.assert_array_equal(result.labels, plain.labels)  # the labels do not change
    expected = rules.SceneLikelihood.from_rates(rates, classes, scenes, weight=0.5).correct(
        result.scene_probs, present)
    assert result.correction == expected and result.scene == "parlor"
    report = json.loads(json.dumps(result.to_report(room)))["scene"]
    assert report["scoring"] == "likelihood" and report["delta"] is None
    assert report["corrected"] == "parlor" and report["explanation"] == expected.explanation
    assert sum(report["posterior"].values()) == pytest.approx(1.0)
    assert plain.to_report(room)["scene"]["scoring"] == "rules"


def test_logistic_scoring_weighs_every_scene_by_the_shares_of_the_points(checkpoint, rules_file,
                                                                          labeler, room):
    import rules

    plain = labeler.label(room)
    counts = np.bincount(plain.labels, minlength=15)
    scenes, classes = labeler.taxonomy.scenes, labeler.taxonomy.classes
    # weights that favour parlors by the room's largest class
    coef = np.zeros((6, 15))
    coef[scenes.index("parlor"), int(np.argmax(counts))] = 5.0
    weights = {"prior_weight": 1.0, "intercept": [0.0] * 6, "coef": coef.tolist(),
               "feature_mean": [-5.0] * 15, "feature_scale": [1.0] * 15}
    config = small_config()
    config.rules = replace(config.rules, scoring="logistic", scene_logistic=weights)
    result = HybridLabeler.from_files(checkpoint, rules_file, config=config).label(room)
    np.testing.assert_array_equal(result.labels, plain.labels)  # the labels do not change
    model = rules.SceneLogistic.from_dict(weights, classes, scenes)
    assert result.correction == model.correct(result.scene_probs, counts)
    np.testing.assert_allclose(result.correction.posterior,
                               model.predict_proba(result.scene_probs[None], counts[None])[0])
    assert result.scene == "parlor"
    report = json.loads(json.dumps(result.to_report(room)))["scene"]
    assert report["scoring"] == "logistic" and report["corrected"] == "parlor"
    assert sum(report["posterior"].values()) == pytest.approx(1.0)
    # with object counts: the labeling's segments, grouped by class; furniture and boards
    # only are counted. A chair bias makes this untrained model's segments chairs
    coef = np.zeros((6, 30))
    coef[scenes.index("office"), 15 + classes.index("chair")] = 5.0
    weights = {**weights, "coef": coef.tolist(), "feature_mean": [-5.0] * 15 + [0.0] * 15,
               "feature_scale": [1.0] * 30}
    bias = [0.0] * 15
    bias[classes.index("chair")] = 10.0
    config.rules = replace(config.rules, scene_logistic=weights)
    config.calibration = replace(config.calibration, segment_class_bias=bias)
    labeler_with_objects = HybridLabeler.from_files(checkpoint, rules_file, config=config)
    prepared = labeler_with_objects.prepare(room)
    result = labeler_with_objects.label_prepared(room, prepared, ("segment_mrf",))["segment_mrf"]
    seg = prepared.grower.segmentation_
    segment_labels = np.zeros(seg.n_segments, np.int64)
    inside = seg.point_segment >= 0
    segment_labels[seg.point_segment[inside]] = result.labels[inside]
    min_points = int(np.ceil(0.001 * seg.sizes.sum()))
    objects = segmentation.count_instances(segment_labels, seg.edges, seg.sizes, 15, min_points)
    objects = np.where(np.isin(classes, ("board", "bed", "chair", "table", "bookshelf",
                                         "pillow", "cushion", "sofa")), objects, 0)
    assert objects[classes.index("chair")] >= 1
    model = rules.SceneLogistic.from_dict(weights, classes, scenes)
    assert model.uses_instances_
    counts = np.bincount(result.labels, minlength=15)
    assert result.correction == model.correct(result.scene_probs, counts, objects)
    assert result.scene == "office"
    with pytest.raises(ValueError, match="needs rules.scene_logistic"):
        replace(config, rules=replace(config.rules, scene_logistic=None))
    config.rules = replace(config.rules, scene_logistic={**weights, "coef": [[0.0] * 15] * 5})
    with pytest.raises(InputError, match=r"rules.scene_logistic.coef must be finite numbers of "
                                         r"shape \(6, 15\)"):
        HybridLabeler.from_files(checkpoint, rules_file, config=config)


def test_likelihood_scoring_needs_rates_of_the_taxonomy_shape(checkpoint, rules_file):
    config = small_config()
    with pytest.raises(ValueError, match="needs rules.detection_rates"):
        replace(config, rules=replace(config.rules, scoring="likelihood"))
    with pytest.raises(ValueError, match="rules.scoring must be one of"):
        replace(config, rules=replace(config.rules, scoring="bayes"))
    config.rules = replace(config.rules, scoring="likelihood",
                           detection_rates=[[0.5] * 15] * 5)
    with pytest.raises(InputError, match=r"rules.detection_rates must have shape \(6, 15\)"):
        HybridLabeler.from_files(checkpoint, rules_file, config=config)
