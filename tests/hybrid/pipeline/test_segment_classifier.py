"""The segment classifier: its features against hand-computed values, its forward pass
against numpy written out, its fit on a problem the mean probabilities cannot solve, its
stored form, and its use by the labeler and the calibration."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from hybrid.calibration import Calibration, Calibrator, apply_class_bias, apply_temperature
from hybrid.calibration.segment_classifier import (
    GEOMETRY_FEATURES,
    SegmentClassifier,
    feature_names,
    segment_features,
)
from hybrid.data.synthetic import generate_room
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.errors import InputError
from hybrid.metrics import confusion_matrix, segmentation_scores
from hybrid.pipeline import HybridLabeler
from segmentation import Segmentation

CLASSES = DEFAULT_TAXONOMY.classes
N_CLASSES = len(CLASSES)


def _segmentation(point_segment, normals, colors=None) -> Segmentation:
    point_segment = np.asarray(point_segment, np.int64)
    n = int(point_segment.max()) + 1
    return Segmentation(point_segment=point_segment,
                        sizes=np.bincount(point_segment[point_segment >= 0], minlength=n),
                        centroids=np.zeros((n, 3)), normals=np.asarray(normals, float),
                        colors=None if colors is None else np.asarray(colors, float),
                        edges=np.zeros((0, 2), np.int64), contact=np.zeros(0, np.int64))


def test_features_of_a_hand_made_room():
    # a 4 m x 2 m box from z = 0 to z = 2.5: floor and ceiling grids, two end walls
    # (segment 2 at x = 0, segment 3 at x = 4), a 0.5 x 0.2 m tabletop at z = 1
    # (segment 4) and one point outside every segment
    gx, gy = np.meshgrid(np.linspace(0, 4, 9), np.linspace(0, 2, 5))
    floor = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    ceiling = floor + [0, 0, 2.5]
    wy, wz = np.meshgrid(np.linspace(0, 2, 5), np.linspace(0, 2.5, 6))
    wall0 = np.column_stack([np.zeros(wy.size), wy.ravel(), wz.ravel()])
    wall4 = wall0 + [4, 0, 0]
    top = np.array([[1.0, 0.9, 1.0], [1.5, 0.9, 1.0], [1.0, 1.1, 1.0], [1.5, 1.1, 1.0]])
    xyz = np.concatenate([floor, ceiling, wall0, wall4, top, [[2.0, 1.0, 1.0]]])
    ids = np.repeat([0, 1, 2, 3, 4, -1], [45, 45, 30, 30, 4, 1])
    normals = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 0.6, 0.8]]
    colors = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [51, 102, 153], [255, 255, 255]]
    probs = np.full((len(xyz), N_CLASSES), 0.5 / (N_CLASSES - 1))
    probs[ids == 4, 9] = 0.5  # the tabletop: table at 1/2, every other class 1/28
    probs[ids != 4, 0] = 0.5
    feats = segment_features(xyz, _segmentation(ids, normals, colors), probs)
    assert feats.shape == (5, len(feature_names(CLASSES)))
    geo = dict(zip(GEOMETRY_FEATURES, feats[:, N_CLASSES:].T, strict=True))
    assert feats[4, 9] == pytest.approx(np.log(0.5))
    assert feats[4, 0] == pytest.approx(np.log(0.5 / 14))
    # floor: the 1 % quantile of z = 0; room height: the 99 % quantile of z = 2.5
    np.testing.assert_allclose(geo["room_height"], 2.5)
    np.testing.assert_allclose(geo["height_mean"], [0, 1, 0.5, 0.5, 0.4], atol=1e-12)
    np.testing.assert_allclose(geo["height_min"], [0, 1, 0, 0, 0.4], atol=1e-12)
    np.testing.assert_allclose(geo["height_span"], [0, 0, 1, 1, 0], atol=1e-12)
    # footprint rectangle [0, 4] x [0, 2]: floor grid points average min(x, 4-x, y, 2-y)
    expected_floor = np.minimum(np.minimum(gx, 4 - gx), np.minimum(gy, 2 - gy)).mean()
    np.testing.assert_allclose(geo["wall_distance"][[0, 2, 3]], [expected_floor, 0, 0],
                               atol=1e-9)
    assert geo["wall_distance"][4] == pytest.approx(np.mean([0.9, 0.9, 0.9, 0.9]))
    np.testing.assert_allclose(geo["extent_major"], [4, 4, 2, 2, 0.5], atol=1e-9)
    np.testing.assert_allclose(geo["extent_minor"], [2, 2, 0, 0, 0.2], atol=1e-9)
    np.testing.assert_allclose(geo["normal_z"], [1, 1, 0, 0, 0.8])
    np.testing.assert_allclose(geo["log_share"], np.log(np.array([45, 45, 30, 30, 4]) / 154))
    np.testing.assert_allclose(np.column_stack([geo["red"], geo["green"], geo["blue"]]),
                               np.asarray(colors) / 255)


def test_features_without_colours_are_neutral_grey():
    room = generate_room("office", 1, points=3000)
    ids = np.arange(len(room)) % 7
    seg = _segmentation(ids, np.tile([0.0, 0.0, 1.0], (7, 1)))
    feats = segment_features(room.xyz, seg, np.full((len(room), N_CLASSES), 1 / N_CLASSES))
    np.testing.assert_allclose(feats[:, N_CLASSES + GEOMETRY_FEATURES.index("red")], 0.5)


def _classifier(weights, biases, mean=None, scale=None) -> SegmentClassifier:
    width = len(feature_names(CLASSES))
    return SegmentClassifier(
        classes=CLASSES, mean=np.zeros(width) if mean is None else mean,
        scale=np.ones(width) if scale is None else scale,
        weights=tuple(np.asarray(w, float) for w in weights),
        biases=tuple(np.asarray(b, float) for b in biases), fitted={})


def test_forward_pass_is_standardise_relu_layers_log_softmax():
    rng = np.random.default_rng(3)
    width = len(feature_names(CLASSES))
    w1, b1 = rng.normal(size=(width, 4)), rng.normal(size=4)
    w2, b2 = rng.normal(size=(4, N_CLASSES)), rng.normal(size=N_CLASSES)
    mean, scale = rng.normal(size=width), rng.uniform(0.5, 2, size=width)
    x = rng.normal(size=(6, width))
    hidden = np.maximum(((x - mean) / scale) @ w1 + b1, 0)
    logits = hidden @ w2 + b2
    expected = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
    got = _classifier([w1, w2], [b1, b2], mean, scale).log_proba(x)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.exp(got).sum(axis=1), 1.0)


def _height_problem(n_segments: int, seed: int):
    # two classes the mean probabilities cannot tell apart (identical rows), which the
    # segment's height tells: chair (8) low, board (5) high; other features noise
    rng = np.random.default_rng(seed)
    width = len(feature_names(CLASSES))
    x = rng.normal(size=(n_segments, width))
    x[:, :N_CLASSES] = np.log(1 / N_CLASSES)
    high = rng.random(n_segments) < 0.5
    x[:, N_CLASSES + GEOMETRY_FEATURES.index("height_mean")] = np.where(high, 0.8, 0.2)
    truth = np.zeros((n_segments, N_CLASSES))
    truth[np.arange(n_segments), np.where(high, 5, 8)] = rng.integers(5, 50, n_segments)
    return x, truth


def test_fit_learns_what_the_mean_probabilities_cannot_tell_and_is_deterministic():
    x, truth = _height_problem(300, 0)
    clf = SegmentClassifier.fit(x, truth, CLASSES, hidden=(16,), epochs=30, batch_size=32,
                                seed=1)
    held_x, held_truth = _height_problem(200, 1)
    assert (clf.log_proba(held_x).argmax(axis=1) == held_truth.argmax(axis=1)).all()
    again = SegmentClassifier.fit(x, truth, CLASSES, hidden=(16,), epochs=30, batch_size=32,
                                  seed=1)
    for a, b in zip(clf.weights, again.weights, strict=True):
        np.testing.assert_array_equal(a, b)
    assert clf.fitted["segments"] == 300


def test_fit_skips_unlabeled_segments_and_refuses_bad_shapes():
    x, truth = _height_problem(50, 2)
    truth[:10] = 0
    assert SegmentClassifier.fit(x, truth, CLASSES, hidden=(4,), epochs=1).fitted[
        "segments"] == 40
    with pytest.raises(InputError, match="segment features must be"):
        SegmentClassifier.fit(x[:, :5], truth, CLASSES)
    with pytest.raises(InputError, match="segment truth must be"):
        SegmentClassifier.fit(x, truth[:, :3], CLASSES)
    with pytest.raises(InputError, match="at least one labeled segment"):
        SegmentClassifier.fit(x, np.zeros_like(truth), CLASSES)


def test_stored_form_round_trips_through_json_and_bad_forms_are_refused():
    x, truth = _height_problem(60, 4)
    clf = SegmentClassifier.fit(x, truth, CLASSES, hidden=(8, 8), epochs=2)
    data = json.loads(json.dumps(clf.to_dict()))
    back = SegmentClassifier.from_dict(data)
    np.testing.assert_array_equal(back.log_proba(x), clf.log_proba(x))
    bad = {
        "version": {**data, "version": 99},
        "features": {**data, "features": data["features"][:-1]},
        "shapes": {**data, "weights": data["weights"][:1], "biases": data["biases"][:1]},
        "nan": {**data, "mean": [float("nan")] + data["mean"][1:]},
        "scale": {**data, "scale": [0.0] + data["scale"][1:]},
        "missing": {k: v for k, v in data.items() if k != "weights"},
    }
    for form in bad.values():
        with pytest.raises(InputError, match="segment_classifier"):
            SegmentClassifier.from_dict(form)


@pytest.fixture(scope="module")
def room():
    return generate_room("office", 4, points=3000)


def test_labeler_decides_the_segments_on_the_classifier(labeler, room):
    # a classifier that says "table" (9) for every segment: the segment labelings give
    # every segmented point table, the point labelings stay the model's
    width = len(feature_names(CLASSES))
    bias = np.zeros(N_CLASSES)
    bias[9] = 5.0
    clf = _classifier([np.zeros((width, N_CLASSES))], [bias])
    with_clf = HybridLabeler(labeler.model, labeler.rules, config=labeler.config,
                             segment_classifier=clf)
    prepared = labeler.prepare(room)
    modes = ["point_argmax", "segment_argmax", "segment_mrf"]
    got = with_clf.label_prepared(room, prepared, modes)
    plain = labeler.label_prepared(room, prepared, modes)
    inside = prepared.grower.segmentation_.point_segment >= 0
    for mode in ("segment_argmax", "segment_mrf"):
        assert (got[mode].labels[inside] == 9).all()
        np.testing.assert_array_equal(got[mode].labels[~inside], plain[mode].labels[~inside])
    np.testing.assert_array_equal(got["point_argmax"].labels, plain["point_argmax"].labels)
    t = got["segment_argmax"].timings
    assert t["total"] == pytest.approx(t["prepare"] + t["segment_classifier"] + t["labeling"]
                                       + t["rules"])
    # switched off in the config: [DetSMRF]'s unaries again
    off = replace(labeler.config, calibration=replace(labeler.config.calibration,
                                                      segment_classifier=False))
    unused = HybridLabeler(labeler.model, labeler.rules, config=off, segment_classifier=clf)
    np.testing.assert_array_equal(
        unused.label_prepared(room, prepared, ["segment_argmax"])["segment_argmax"].labels,
        plain["segment_argmax"].labels)


def test_labeler_refuses_a_classifier_of_other_classes(labeler):
    clf = _classifier([np.zeros((len(feature_names(CLASSES)), N_CLASSES))], [np.zeros(15)])
    other = replace(clf, classes=tuple(reversed(CLASSES)))
    with pytest.raises(InputError, match="fitted for the classes"):
        HybridLabeler(labeler.model, labeler.rules, config=labeler.config,
                      segment_classifier=other)


def test_calibration_file_carries_the_classifier(tmp_path):
    x, truth = _height_problem(40, 5)
    clf = SegmentClassifier.fit(x, truth, CLASSES, hidden=(4,), epochs=1)
    path = Calibration(values={"calibration": {"segment_classifier": True}},
                       segment_classifier=clf.to_dict()).save(tmp_path / "cal.json")
    loaded = Calibration.load(path)
    np.testing.assert_array_equal(loaded.classifier().log_proba(x), clf.log_proba(x))
    assert Calibration.load(Calibration(values={}).save(tmp_path / "none.json")
                            ).classifier() is None
    data = json.loads(path.read_text())
    data["segment_classifier"]["weights"] = []
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match="cal.json: segment_classifier"):
        Calibration.load(path)


def test_calibrator_scores_the_classifier_out_of_fold(labeler):
    rooms = [generate_room(scene, k, points=2500) for scene, k in
             (("bedroom", 1), ("office", 2), ("parlor", 3), ("office", 4))]
    options = {"lams": (0.0,), "etas": (0.8,), "voxel_lams": (), "deltas": (),
               "classifier_hidden": (16,), "classifier_epochs": 20, "min_gain": 0.0}
    cal = Calibrator(**options).fit(labeler, rooms, progress=False)
    search = cal.search_["segment_classifier"]
    # by hand: fold k = rooms k, k + 2; fit on the other fold, label the held-out segments
    floor = labeler.config.mrf.floor
    feats = [segment_features(r.xyz, p.grower.segmentation_, p.point_probs, floor)
             for r, p in zip(rooms, cal.prepared_, strict=True)]
    hists = []
    for r, p in zip(rooms, cal.prepared_, strict=True):
        seg = p.grower.segmentation_
        use = seg.point_segment >= 0
        hist = np.zeros((seg.n_segments, N_CLASSES), np.int64)
        np.add.at(hist, (seg.point_segment[use], r.labels[use]), 1)
        hists.append(hist)
    confusion = np.zeros((N_CLASSES, N_CLASSES), np.int64)
    for fold in (0, 1):
        train = [i for i in range(4) if i % 2 != fold]
        clf = SegmentClassifier.fit(np.concatenate([feats[i] for i in train]),
                                    np.concatenate([hists[i] for i in train]), CLASSES,
                                    hidden=(16,), epochs=20, seed=0)
        for i in range(4):
            if i % 2 != fold:
                continue
            seg = cal.prepared_[i].grower.segmentation_
            labels = clf.log_proba(feats[i]).argmax(axis=1)[seg.point_segment]
            probs = apply_temperature(cal.prepared_[i].point_probs, cal.class_temperature_)
            outside = apply_class_bias(probs, cal.segment_class_bias_).argmax(axis=1)
            labels = np.where(seg.point_segment >= 0, labels, outside)
            confusion += confusion_matrix(rooms[i].labels, labels, N_CLASSES)
    assert search["out_of_fold_miou"] == pytest.approx(segmentation_scores(confusion).miou)
    assert search["kept"] == (search["out_of_fold_miou"] - search["segment_argmax_miou"] >= 0)
    if search["kept"]:
        assert cal.config_.calibration.segment_classifier
        assert cal.calibration_.segment_classifier is not None
        assert cal.calibration_.values["calibration"]["segment_classifier"] is True
    # switched off: nothing fitted, nothing stored
    off = Calibrator(**options, segment_classifier=False).fit(labeler, rooms, progress=False)
    assert off.segment_classifier_ is None and "segment_classifier" not in off.search_
    assert off.calibration_.segment_classifier is None


def test_bundled_labeler_carries_the_shipped_classifier():
    from hybrid.pipeline import load_pipeline_config

    shipped = HybridLabeler.from_files()
    assert shipped.uses_segment_classifier
    assert shipped.segment_classifier.classes == CLASSES
    for override in ("calibration.segment_classifier=false", "calibration.file=none"):
        labeler = HybridLabeler.from_files(config=load_pipeline_config(overrides=[override]))
        assert labeler.segment_classifier is None and not labeler.uses_segment_classifier
