"""Calibrator and the pipeline's calibration hooks on tiny synthetic rooms (untrained
model: the assertions are about the fit's contracts, checked against the pipeline)."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import numpy as np
import pytest

import mrf
import rules
from hybrid.calibration import (
    Calibration,
    Calibrator,
    apply_class_bias,
    apply_temperature,
    fit_temperature,
)
from hybrid.calibration.fit import (
    best_rules,
    best_scoring,
    cross_validated_rules,
    log_loss,
    out_of_fold_likelihood,
    out_of_fold_logistic,
)
from hybrid.cli.main import main
from hybrid.data.synthetic import generate_room, write_benchmark
from hybrid.errors import InputError
from hybrid.metrics import calibrated_ece_reference
from hybrid.pipeline import HybridLabeler
from hybrid.pipeline.ablation import evaluate_modes
from hybrid.pipeline.labeler import (
    edge_factors,
    majority_segment_labels,
    presence_rules,
    segment_instances,
    segment_unary,
)

# bedroom rooms: {bed}, {bed}; office rooms: {bed, board}, {board}
LIKELIHOOD_PRESENT = np.array([[1, 0], [1, 0], [1, 1], [0, 1]], bool)
# the segment classifier has tests of its own (tests/hybrid/calibration): these check the
# grids on [DetSMRF]'s unaries, which the pipeline reproduces from the same cache
GRID = {"lams": (0.0, 0.5, 3.0), "etas": (0.0, 0.8), "voxel_lams": (0.0, 0.5),
        "deltas": (0.0, 0.2, 1.0), "presence_min_points": (20, 200),
        "presence_min_fractions": (0.005,), "segment_classifier": False}


@pytest.fixture(scope="module")
def rooms():
    return [generate_room(scene, k, points=2500) for scene, k in
            (("bedroom", 1), ("office", 2), ("parlor", 3))]


@pytest.fixture(scope="module")
def fitted(labeler, rooms):
    return Calibrator(**GRID).fit(labeler, rooms, progress=False, fitted_on={"data": "tiny"})


def test_temperatures_minimise_the_nll_of_the_cached_inference(fitted, rooms):
    probs = np.concatenate([p.point_probs for p in fitted.prepared_])
    labels = np.concatenate([r.labels for r in rooms])
    assert fitted.class_temperature_ == pytest.approx(fit_temperature(probs, labels), rel=1e-6)
    scenes = np.stack([p.scene_probs for p in fitted.prepared_])
    assert fitted.scene_temperature_ == pytest.approx(
        fit_temperature(scenes, [r.scene for r in rooms]), rel=1e-6)


def test_chosen_mrf_is_the_best_pipeline_labeling(fitted, labeler, rooms):
    # every grid point scored again by the pipeline itself from the same cache
    base = fitted.config_
    scores = {}
    for entry in fitted.search_["segment_mrf"]:
        config = replace(base, mrf=replace(base.mrf, lam=entry["lam"], eta=entry["eta"],
                                           edge_weights=entry["edge_weights"],
                                           unary_scale=entry["unary_scale"]))
        report = evaluate_modes(HybridLabeler(labeler.model, labeler.rules, config=config),
                                rooms, ["segment_mrf"], progress=False,
                                prepared=fitted.prepared_)
        scores[(entry["unary_scale"], entry["edge_weights"], entry["eta"], entry["lam"])] = report["modes"][
            "segment_mrf"]["miou"]
        assert report["modes"]["segment_mrf"]["miou"] == pytest.approx(entry["miou"])
    assert len(scores) == 2 * 3 * 2 * 3
    chosen = (fitted.mrf_["unary_scale"], fitted.mrf_["edge_weights"], fitted.mrf_["eta"],
              fitted.mrf_["lam"])
    assert scores[chosen] == pytest.approx(max(scores.values()))
    after = fitted.validation_["after"]["modes"]
    assert after["segment_mrf"]["miou"] == pytest.approx(scores[chosen])
    # lam = 0 is in the grid, so the MRF is never below the segment argmax on the fit rooms
    assert after["segment_mrf"]["miou"] >= after["segment_argmax"]["miou"] - 1e-12


def test_chosen_rules_and_voxel_lambda_are_the_best(fitted):
    best_voxel = max(e["miou"] for e in fitted.search_["voxel_mrf"])
    assert fitted.validation_["after"]["modes"]["voxel_mrf"]["miou"] == pytest.approx(best_voxel)
    candidates = fitted.search_["rules"]
    # 3 deltas x 2 presence settings, then 4 likelihood weights x the one presence fraction,
    # then the 5 logistic penalties
    assert [c["scoring"] for c in candidates] == (["rules"] * 6 + ["likelihood"] * 4
                                                  + ["logistic"] * 5)
    assert all(c["presence_min_points"] is None for c in candidates[6:])
    cv = fitted.search_["rules_cv"]
    chosen = cv["chosen"]
    # the scoring of best cross-validated choice (the first of equals), then its best
    # candidate on every room
    assert "rules" in cv["scorings"] and set(cv["scorings"]) <= {"rules", "likelihood",
                                                                 "logistic"}
    assert chosen["scoring"] == max(cv["scorings"], key=cv["scorings"].get)
    assert cv["scene_oacc_rules"] == cv["scorings"][chosen["scoring"]]
    # a likelihood or logistic candidate that fits worse than the model is never chosen
    for c in candidates[6:]:
        assert c["eligible"] == (c["log_loss"] <= cv["model_log_loss"])
    assert chosen["eligible"]
    family = [c for c in candidates if c["scoring"] == chosen["scoring"] and c["eligible"]]
    best = max(c["scene_oacc"] for c in family)
    assert chosen in family and chosen["scene_oacc"] == best
    # ties go to the fewest changed scenes
    assert chosen["changed"] == min(c["changed"] for c in family if c["scene_oacc"] == best)
    after = fitted.validation_["after"]["scene"]
    shared = ("presence_min_points", "presence_min_fraction")
    assert {k: fitted.rules_[k] for k in shared} == {k: chosen[k] for k in shared}
    if fitted.search_["rules_cv"]["kept"]:
        assert fitted.rules_["scoring"] == chosen["scoring"]
        if chosen["scoring"] == "rules":
            assert fitted.rules_["delta"] == chosen["delta"]
            assert after["oacc_rules"] == pytest.approx(best)
        elif chosen["scoring"] == "likelihood":
            assert fitted.rules_["likelihood_weight"] == chosen["likelihood_weight"]
        else:
            assert set(fitted.rules_["scene_logistic"]) == {
                "prior_weight", "intercept", "coef", "feature_mean", "feature_scale"}
    else:
        assert (fitted.rules_["scoring"], fitted.rules_["delta"]) == ("rules", 0.0)
        assert "detection_rates" not in fitted.rules_ and "scene_logistic" not in fitted.rules_
        assert after["oacc_rules"] == pytest.approx(after["oacc_model"])


def test_rules_choice_and_its_cross_validation_by_hand():
    # 3 candidates x 4 rooms; candidate 0 changes nothing (the model's own scenes)
    right = np.array([[1, 1, 0, 0], [1, 1, 1, 0], [0, 1, 0, 1]], bool)
    changed = np.array([[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]], bool)
    every = np.ones(4, bool)
    assert best_rules(right, changed, every) == 1                       # 3 right of 4
    # rooms 1, 3: candidate 2 has both right; rooms 0, 2: candidate 1 has both
    assert best_rules(right, changed, np.array([0, 1, 0, 1], bool)) == 2
    assert best_rules(right, changed, np.array([1, 0, 1, 0], bool)) == 1
    # fold 0 (rooms 0, 2) decided by candidate 2 -> wrong, wrong; fold 1 (rooms 1, 3) by
    # candidate 1 -> right, wrong: 1 of 4 held out against the model's 2 of 4
    np.testing.assert_array_equal(cross_validated_rules(right, changed, 2), [0, 1, 0, 0])
    # ties: equal accuracy goes to fewer changes, then to the earlier candidate
    tied_right = np.array([[1, 0], [1, 0], [1, 0]], bool)
    tied_changed = np.array([[1, 1], [0, 1], [0, 1]], bool)
    assert best_rules(tied_right, tied_changed, np.ones(2, bool)) == 1


def test_scoring_choice_by_its_cross_validated_choice_by_hand():
    # 4 rooms; two likelihood candidates, one of them right everywhere by luck on fold 1's
    # rooms only, and one logistic candidate right on 3 of 4 everywhere
    scorings = np.array(["likelihood", "likelihood", "logistic"])
    right = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [1, 1, 1, 0]], bool)
    changed = np.zeros((3, 4), bool)
    scoring, right_cv, accuracy = best_scoring(scorings, right, changed, 2)
    # likelihood: fold 0 (rooms 0, 2) by the winner on rooms 1, 3 (candidate 1) -> wrong,
    # wrong; fold 1 by candidate 0 -> wrong, wrong: 0 of 4. Logistic: its one candidate
    assert accuracy == {"likelihood": 0.0, "logistic": 0.75}
    assert scoring == "logistic"
    np.testing.assert_array_equal(right_cv, [1, 1, 1, 0])
    # equal held-out accuracy: the scoring listed first
    scoring, _, accuracy = best_scoring(np.array(["rules", "logistic"]), right[[2, 2]],
                                        changed[:2], 2)
    assert scoring == "rules" and accuracy == {"rules": 0.75, "logistic": 0.75}


def test_rules_stay_on_only_when_they_gain_under_cross_validation(fitted):
    cv = fitted.search_["rules_cv"]
    assert cv["folds"] == 2
    after = fitted.validation_["after"]["scene"]
    assert cv["scene_oacc_model"] == pytest.approx(after["oacc_model"])
    assert cv["gain"] == pytest.approx(cv["scene_oacc_rules"] - cv["scene_oacc_model"])
    assert cv["kept"] == (cv["gain"] >= fitted.min_gain and cv["chosen"]["changed"] > 0)
    if not cv["kept"]:
        assert fitted.rules_["delta"] == 0.0
        assert after["changed"] == 0


def test_rules_that_gain_under_cross_validation_stay_on(labeler, rooms):
    # a rules stand-in that decides every room right at delta >= 0.2 (the rooms are told
    # apart by their scene probabilities)
    miner = copy.copy(labeler.rules)
    real_correct = labeler.rules.correct
    prepared = [labeler.prepare(room) for room in rooms]

    def correct(probs, present, delta=0.1):
        correction = real_correct(probs, present, delta=0.0)
        if delta < 0.2:
            return correction
        # a temperature scales the log-probabilities: the own room's correlate exactly
        room = max(range(len(rooms)), key=lambda i: np.corrcoef(
            np.log(prepared[i].scene_probs), np.log(probs))[0, 1])
        truth = labeler.taxonomy.scenes[rooms[room].scene]
        return replace(correction, scene=truth, changed=truth != correction.model_scene)

    miner.correct = correct
    faked = HybridLabeler(labeler.model, miner, config=labeler.config)
    fitted = Calibrator(**GRID, min_gain=0.0).fit(faked, rooms, progress=False,
                                                 prepared=prepared)
    after = fitted.validation_["after"]["scene"]
    assert after["oacc_model"] < 1  # the untrained model misses some scene
    cv = fitted.search_["rules_cv"]
    assert cv["kept"] and cv["gain"] >= 0
    assert fitted.rules_["delta"] == 0.2  # the smallest delta that fixes every room
    assert after["oacc_rules"] == 1.0 and after["changed"] == after["fixed"] > 0



@pytest.fixture(scope="module")
def misled_rooms(labeler):
    """Twelve rooms, each fold two bedrooms, offices and parlors; the labels are told the
    truth (near one-hot class probabilities) and the scene head is wrong on every room,
    with a margin that the elements the labels show can overturn."""
    scenes = ("bedroom", "office", "parlor") * 4
    rooms = [generate_room(scene, 10 + i, points=2500) for i, scene in enumerate(scenes)]
    names = labeler.taxonomy.scenes
    prepared = []
    for room in rooms:
        prep = labeler.prepare(room)
        truth, wrong = room.scene, names.index(scenes[(scenes.index(names[room.scene]) + 1) % 3])
        probs = np.full(len(names), 0.05 / (len(names) - 2))
        probs[truth], probs[wrong] = 0.40, 0.55
        point_probs = np.full((len(room.labels), 15), 0.01 / 14, np.float32)
        point_probs[np.arange(len(room.labels)), room.labels] = 0.99
        prepared.append(replace(prep, point_probs=point_probs, scene_probs=probs))
    return rooms, prepared


def test_likelihood_scoring_that_gains_under_cross_validation_is_chosen(labeler, misled_rooms):
    rooms, prepared = misled_rooms
    names = labeler.taxonomy.scenes
    fitted = Calibrator(**{**GRID, "deltas": (0.0,)}, temperatures=False, class_bias=False,
                        likelihood_weights=(0.5,), logistic_l2s=()).fit(
        labeler, rooms, progress=False, prepared=prepared)
    cv = fitted.search_["rules_cv"]
    assert cv["scene_oacc_model"] == 0.0
    assert cv["kept"] and cv["chosen"]["scoring"] == "likelihood" and cv["gain"] > 0
    assert fitted.rules_["scoring"] == "likelihood" and fitted.rules_["likelihood_weight"] == 0.5
    # the written rates are the detection rates of every room at the chosen fraction
    present = []
    for room, prep in zip(rooms, prepared, strict=True):
        labels = fitted_labeler(labeler, fitted).label_prepared(
            room, prep, ("segment_mrf",))["segment_mrf"].labels
        present.append(rules.detected(np.bincount(labels, minlength=15),
                                      fitted.rules_["presence_min_fraction"]))
    expected = rules.SceneLikelihood().fit(present, [r.scene for r in rooms],
                                           labeler.taxonomy.classes, names)
    np.testing.assert_allclose(fitted.rules_["detection_rates"], expected.detection_rates_)
    after = fitted.validation_["after"]["scene"]
    assert after["oacc_rules"] == 1.0 and after["fixed"] == len(rooms)


def test_logistic_scoring_that_gains_under_cross_validation_is_chosen(labeler, misled_rooms):
    rooms, prepared = misled_rooms
    names = labeler.taxonomy.scenes
    fitted = Calibrator(**{**GRID, "deltas": (0.0,)}, temperatures=False, class_bias=False,
                        likelihood_weights=(), logistic_l2s=(0.01, 1.0)).fit(
        labeler, rooms, progress=False, prepared=prepared)
    cv = fitted.search_["rules_cv"]
    assert cv["kept"] and cv["chosen"]["scoring"] == "logistic" and cv["gain"] > 0
    logistic = [c for c in fitted.search_["rules"] if c["scoring"] == "logistic"]
    assert [c["logistic_l2"] for c in logistic] == [0.01, 1.0]
    # both fit the held-out rooms better than the model, which is wrong on every room
    assert all(c["eligible"] and c["log_loss"] < cv["model_log_loss"] for c in logistic)
    assert cv["model_log_loss"] == pytest.approx(-np.log(0.40))
    assert fitted.rules_["scoring"] == "logistic"
    # the written weights are a fit on every room's labels (shares and objects) at the
    # chosen penalty
    counts, instances = [], []
    for room, prep in zip(rooms, prepared, strict=True):
        labels = fitted_labeler(labeler, fitted).label_prepared(
            room, prep, ("segment_mrf",))["segment_mrf"].labels
        counts.append(np.bincount(labels, minlength=15))
        seg = prep.grower.segmentation_
        instances.append(segment_instances(seg, majority_segment_labels(seg, labels, 15),
                                           labeler.taxonomy.classes))
    expected = rules.SceneLogistic(l2=cv["chosen"]["logistic_l2"]).fit(
        np.stack([p.scene_probs for p in prepared]), np.stack(counts),
        [r.scene for r in rooms], labeler.taxonomy.classes, names, np.stack(instances))
    stored = rules.SceneLogistic.from_dict(fitted.rules_["scene_logistic"],
                                           labeler.taxonomy.classes, names)
    np.testing.assert_allclose(stored.coef_, expected.coef_)
    after = fitted.validation_["after"]
    assert after["scene"]["oacc_rules"] == 1.0 and after["scene"]["fixed"] == len(rooms)
    assert after["ece"]["scene_final"] is not None  # the posterior's calibration is reported


def test_out_of_fold_logistic_comes_from_the_other_folds():
    rng = np.random.default_rng(0)
    probs = rng.dirichlet([1, 1], 8)
    counts = rng.integers(0, 100, (8, 2))
    labels = np.arange(8) % 3 % 2
    elements, scenes = ["bed", "board"], ["bedroom", "office"]
    chosen, posterior = out_of_fold_logistic(probs, counts, labels, 0.1, 2, elements, scenes)
    for fold in (0, 1):
        held = np.arange(8) % 2 == fold
        model = rules.SceneLogistic(l2=0.1).fit(probs[~held], counts[~held], labels[~held],
                                                elements, scenes)
        np.testing.assert_array_equal(chosen[held], model.predict(probs[held], counts[held]))
        np.testing.assert_allclose(posterior[held], model.predict_proba(probs[held], counts[held]))
    assert log_loss(posterior, labels) == pytest.approx(
        -np.mean(np.log(posterior[np.arange(8), labels])))


def fitted_labeler(labeler: HybridLabeler, fitted: Calibrator) -> HybridLabeler:
    return HybridLabeler(labeler.model, labeler.rules, config=fitted.config_)

def test_out_of_fold_scenes_come_from_the_other_folds_rates():
    probs = np.array([[0.3, 0.7], [0.8, 0.2], [0.6, 0.4], [0.45, 0.55]])
    labels = np.array([0, 0, 1, 1])
    elements, scenes = ["bed", "board"], ["bedroom", "office"]
    chosen, posterior = out_of_fold_likelihood(LIKELIHOOD_PRESENT, labels, probs, 1.0, 2,
                                               elements, scenes)
    # room 0 (fold 0) from rooms 1 and 3: bedroom bed 2/3 board 1/3, office bed 1/3 board 2/3;
    # bed seen, board not: bedroom 0.3 * 2/3 * 2/3 = 0.133 > office 0.7 * 1/3 * 1/3 = 0.078
    assert chosen[0] == 0
    for fold in (0, 1):
        held = np.arange(4) % 2 == fold
        model = rules.SceneLikelihood(weight=1.0).fit(LIKELIHOOD_PRESENT[~held], labels[~held],
                                                      elements, scenes)
        np.testing.assert_array_equal(chosen[held],
                                      model.predict(probs[held], LIKELIHOOD_PRESENT[held]))
        np.testing.assert_allclose(posterior[held],
                                   model.predict_proba(probs[held], LIKELIHOOD_PRESENT[held]))
    # room 0 by hand: 0.133 / (0.133 + 0.078)
    np.testing.assert_allclose(posterior[0], np.array([0.3 * 4 / 9, 0.7 / 9]) / (0.3 * 4 / 9 + 0.7 / 9))


def test_file_holds_values_scores_and_provenance(fitted, tmp_path):
    path = fitted.calibration_.save(tmp_path / "cal.json")
    data = json.loads(path.read_text())
    assert data["values"]["mrf"] == fitted.mrf_
    assert data["values"]["rules"] == fitted.rules_
    assert data["fitted_on"] == {"rooms": 3, "data": "tiny"}
    for when in ("before", "after"):
        assert set(data["validation"][when]) == {"modes", "scene", "ece"}
        assert 0 <= data["validation"][when]["ece"]["class"] <= 1
    applied = Calibration.load(path).apply(fitted.config_)
    assert applied.mrf.lam == fitted.mrf_["lam"]


def test_before_scores_are_the_starting_pipeline(fitted, labeler, rooms):
    report = evaluate_modes(labeler, rooms, progress=False, prepared=fitted.prepared_)
    before = fitted.validation_["before"]
    for mode, scores in report["modes"].items():
        assert before["modes"][mode]["miou"] == pytest.approx(scores["miou"])
    assert before["ece"]["class"] == pytest.approx(report["calibration"]["ece_class"])
    scene_conf = [float(labeler.label(room).scene_probs.max()) for room in rooms]
    reference = calibrated_ece_reference(scene_conf)
    assert before["ece"]["scene_reference"] == report["calibration"]["ece_scene_reference"] \
        == {"mean": pytest.approx(reference[0]), "p95": pytest.approx(reference[1])}
    assert before["scene"]["oacc_rules"] == pytest.approx(report["scene"]["oacc_rules"])


def test_labeler_applies_the_temperatures(labeler, rooms):
    room = rooms[0]
    prepared = labeler.prepare(room)
    config = replace(labeler.config, calibration=replace(
        labeler.config.calibration, class_temperature=2.0, scene_temperature=0.5))
    hot = HybridLabeler(labeler.model, labeler.rules, config=config)
    result = hot.label_prepared(room, prepared, ["segment_argmax"])["segment_argmax"]
    np.testing.assert_allclose(result.point_probs, apply_temperature(prepared.point_probs, 2.0),
                               rtol=1e-6)
    np.testing.assert_allclose(result.scene_probs, apply_temperature(prepared.scene_probs, 0.5),
                               rtol=1e-6)
    report = result.to_report(room)
    assert report["config"]["calibration"]["class_temperature"] == 2.0


def test_labeler_decides_on_the_class_biases_and_reports_the_tempered_probabilities(
        labeler, rooms):
    room = rooms[1]
    prepared = labeler.prepare(room)
    n = labeler.taxonomy.n_classes
    point_bias, segment_bias = np.zeros(n), np.zeros(n)
    point_bias[3] = 50.0     # class 3 wins every point where the model gives it anything
    segment_bias[4] = 50.0   # class 4 every segment
    config = replace(labeler.config, calibration=replace(
        labeler.config.calibration, class_temperature=2.0,
        point_class_bias=point_bias.tolist(), segment_class_bias=segment_bias.tolist()))
    biased = HybridLabeler(labeler.model, labeler.rules, config=config)
    results = biased.label_prepared(room, prepared, ["point_argmax", "segment_argmax"])
    tempered = apply_temperature(prepared.point_probs, 2.0)
    expected = np.where(tempered[:, 3] > 0, 3, tempered.argmax(axis=1))
    np.testing.assert_array_equal(results["point_argmax"].labels, expected)
    np.testing.assert_allclose(results["point_argmax"].point_probs, tempered, rtol=1e-6)
    np.testing.assert_allclose(results["segment_argmax"].point_probs, tempered, rtol=1e-6)
    seg = prepared.grower.segmentation_
    unary = segment_unary(apply_class_bias(tempered, segment_bias), seg,
                          labeler.config.mrf.floor)
    inside = seg.point_segment >= 0
    np.testing.assert_array_equal(results["segment_argmax"].labels[inside],
                                  unary.argmin(axis=1)[seg.point_segment[inside]])
    assert (results["segment_argmax"].labels[inside] == 4).mean() > 0.9
    with pytest.raises(InputError, match="point_class_bias has 2 values for the model's 15 "
                                         "classes"):
        HybridLabeler(labeler.model, labeler.rules, config=replace(
            labeler.config, calibration=replace(labeler.config.calibration,
                                                point_class_bias=[0.0, 1.0])))


@pytest.mark.parametrize(("kind", "mode"), [("segment", "segment_argmax"),
                                            ("point", "point_argmax")])
def test_fitted_class_biases_score_as_the_pipeline_labels(fitted, labeler, rooms, kind, mode):
    search = fitted.search_["class_bias"][kind]
    np.testing.assert_allclose(search["applied"],
                               search["shrinkage"] * np.asarray(search["fitted"]))
    for key, bias in (("miou_before", None), ("miou_after", search["applied"])):
        config = replace(fitted.config_, calibration=replace(
            fitted.config_.calibration, **{f"{kind}_class_bias": bias}))
        report = evaluate_modes(HybridLabeler(labeler.model, labeler.rules, config=config),
                                rooms, [mode], progress=False, prepared=fitted.prepared_)
        assert report["modes"][mode]["miou"] == pytest.approx(search[key], abs=1e-9)
    # kept only with a held-out gain of min_gain over no biases, and then in the file
    cv = search["cv_miou"]
    kept = cv[str(search["shrinkage"])] - cv["0.0"] >= 0.005 and any(search["applied"])
    assert search["kept"] == kept
    assert fitted.calibration_.values["calibration"][f"{kind}_class_bias"] == (
        search["applied"] if kept else None)


def test_contrast_weights_reach_the_segment_mrf(labeler, rooms):
    room = rooms[1]
    prepared = labeler.prepare(room)
    config = replace(labeler.config, mrf=replace(labeler.config.mrf, edge_weights="contrast",
                                                 lam=2.0))
    result = HybridLabeler(labeler.model, labeler.rules, config=config).label_prepared(
        room, prepared, ["segment_mrf"])["segment_mrf"]
    seg = prepared.grower.segmentation_
    factors = edge_factors(seg, "contrast")
    np.testing.assert_allclose(
        factors, mrf.contrast_weights(seg.edges, seg.colors, seg.normals, seg.contact))
    unary = mrf.unary_from_point_probs(prepared.point_probs, seg.point_segment,
                                       n_segments=seg.n_segments)
    weights = mrf.pairwise_weights(seg.normals, seg.edges, 2.0, 0.8, factors)
    labels = np.where(seg.point_segment >= 0, result.labels, -1)
    node = np.zeros(seg.n_segments, np.int64)
    node[seg.point_segment[seg.point_segment >= 0]] = labels[seg.point_segment >= 0]
    assert result.mrf.final_energy == pytest.approx(mrf.energy(node, unary, seg.edges, weights))
    assert edge_factors(seg, "uniform") is None
    np.testing.assert_array_equal(edge_factors(seg, "contact"), seg.contact)


def test_size_scaled_unaries_weigh_segments_by_their_points(labeler, rooms):
    prepared = labeler.prepare(rooms[2])
    seg = prepared.grower.segmentation_
    mean = segment_unary(prepared.point_probs, seg, 1e-6)
    size = segment_unary(prepared.point_probs, seg, 1e-6, "size")
    np.testing.assert_allclose(size, mean * seg.sizes[:, None] / seg.sizes.mean())
    # the point-level data term: sum over the segment's points of -ln p, over the mean size
    v = int(np.argmax(seg.sizes))
    points = prepared.point_probs[seg.point_segment == v].astype(np.float64)
    np.testing.assert_allclose(size[v], -np.log(np.maximum(points, 1e-6)).sum(axis=0)
                               / seg.sizes.mean(), rtol=1e-6)
    config = replace(labeler.config, mrf=replace(labeler.config.mrf, unary_scale="size"))
    result = HybridLabeler(labeler.model, labeler.rules, config=config).label_prepared(
        rooms[2], prepared, ["segment_mrf"])["segment_mrf"]
    node = np.zeros(seg.n_segments, np.int64)
    inside = seg.point_segment >= 0
    node[seg.point_segment[inside]] = result.labels[inside]
    weights = mrf.pairwise_weights(seg.normals, seg.edges, 0.5, 0.8)
    assert result.mrf.final_energy == pytest.approx(mrf.energy(node, size, seg.edges, weights))


def test_presence_overrides_apply_to_a_copy(labeler):
    miner = labeler.rules
    config = replace(labeler.config, rules=replace(labeler.config.rules,
                                                   presence_min_points=7))
    changed = presence_rules(miner, config)
    assert changed is not miner and changed.presence_min_points == 7
    assert miner.presence_min_points != 7
    counts = np.zeros(15, np.int64)
    counts[3] = 8
    counts[0] = 100000  # 8 points are far below any fraction threshold
    assert "door" in changed.present_elements(counts)
    assert "door" not in miner.present_elements(counts)
    assert presence_rules(miner, labeler.config) is miner


@pytest.mark.parametrize(("params", "match"), [
    ({"lams": ()}, "lams needs at least one value"),
    ({"lams": (-1.0,)}, r"lams must hold numbers in \[0.0, inf\]"),
    ({"etas": (1.5,)}, r"etas must hold numbers in \[0.0, 1.0\]"),
    ({"edge_weights": ("bogus",)}, "edge_weights must be a non-empty subset of uniform"),
    ({"presence_min_points": (0,)}, "presence_min_points must hold integers >= 1"),
    ({"classifier_hidden": (64, 0)}, "classifier_hidden must hold integers >= 1"),
    ({"segment_classifier": "yes"}, "segment_classifier must be true or false"),
    ({"unary_scales": ("sum",)}, "unary_scales must be a non-empty subset of mean, size"),
    ({"bias_shrinkages": (1.5,)}, r"bias_shrinkages must hold numbers in \[0.0, 1.0\]"),
    ({"bias_grid": ()}, "bias_grid needs at least one value"),
])
def test_bad_grids_are_refused(params, match):
    with pytest.raises(InputError, match=match):
        Calibrator(**params)._validate_params()


@pytest.mark.parametrize(("params", "error", "match"), [
    ({"nll_points": 0}, ValueError, "nll_points == 0, must be >= 1"),
    ({"nll_points": 2.5}, TypeError, "nll_points must be an instance of int, not float"),
    ({"seed": -1}, ValueError, "seed == -1, must be >= 0"),
    ({"bias_folds": 1}, ValueError, "bias_folds == 1, must be >= 2"),
    ({"rules_folds": 1}, ValueError, "rules_folds == 1, must be >= 2"),
])
def test_bad_counts_are_refused(params, error, match):
    with pytest.raises(error, match=match):
        Calibrator(**params)._validate_params()


def test_unlabeled_or_no_rooms_are_refused(labeler, rooms):
    with pytest.raises(InputError, match="at least one labeled room"):
        Calibrator().fit(labeler, [], progress=False)
    with pytest.raises(InputError, match="no scene or point labels"):
        Calibrator().fit(labeler, [replace(rooms[0], scene=-1)], progress=False)


def test_calibrate_command_and_label_with_the_file(capsys, tmp_path, checkpoint, rules_file,
                                                   rooms):
    root = write_benchmark(tmp_path / "data", 2, seed=5, points=2500, progress=False,
                           split=(0.5, 0.5, 0.0))
    out = tmp_path / "cal.json"
    common = ["--model", str(checkpoint), "--rules", str(rules_file),
              "--set", "inference.votes=1", "--set", "inference.n_points=1024"]
    args = ["calibrate", "--data", str(root), "--out", str(out), "--limit", "2", "--lams", "0,1",
            "--etas", "0.8", "--voxel-lams", "", "--deltas", "0,0.3", "--presence-points",
            "50", "--presence-fractions", "0.005", "--no-class-bias", *common]
    assert main(["--quiet", *args]) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    assert "segment_mrf" in captured.out and "ECE classes" in captured.out
    data = json.loads(out.read_text())
    assert data["fitted_on"]["split"] == "val" and data["fitted_on"]["rooms"] == 2
    assert data["values"]["mrf"]["lam"] in (0.0, 1.0)
    assert data["values"]["voxel"]["lam"] is None  # empty grid keeps it
    # --no-class-bias keeps the starting config's: none
    assert data["values"]["calibration"]["segment_class_bias"] is None
    assert data["values"]["calibration"]["point_class_bias"] is None
    # an existing file is kept unless --overwrite
    assert main(args) == 1
    assert "exists; pass --overwrite" in capsys.readouterr().err
    # several data roots are fitted on together, in the order given
    other = write_benchmark(tmp_path / "other", 2, seed=6, points=2500, progress=False,
                            split=(0.5, 0.5, 0.0))
    both = tmp_path / "both.json"
    two = [a if a != str(out) else str(both) for a in args]
    two[two.index(str(root))] = str(other)
    two[two.index("--data") + 1:two.index("--data") + 1] = [str(root)]
    two[two.index("--limit") + 1] = "8"  # 6 val rooms in root, 2 more from other
    assert main(["--quiet", *two]) == 0, capsys.readouterr().err
    capsys.readouterr()
    fitted = json.loads(both.read_text())["fitted_on"]
    assert fitted["data"] == [str(root), str(other)] and fitted["rooms"] == 8
    # hybrid label applies it, and the report says so
    cloud = tmp_path / "room.ply"
    from hybrid.data.io import write_cloud
    write_cloud(cloud, rooms[0])
    code = main(["label", str(cloud), "--out", str(tmp_path / "lab"), "--no-png",
                 "--calibration", str(out), "--set", "rules.delta=0.45", *common])
    assert code == 0, capsys.readouterr().err
    report = json.loads((tmp_path / "lab" / "room.report.json").read_text())
    assert report["config"]["calibration"]["file"] == str(out)
    assert report["config"]["calibration"]["class_temperature"] == pytest.approx(
        data["values"]["calibration"]["class_temperature"])
    assert report["config"]["mrf"]["lam"] == data["values"]["mrf"]["lam"]
    assert report["config"]["rules"]["delta"] == 0.45  # --set beats the calibration
    code = main(["label", str(cloud), "--out", str(tmp_path / "lab2"), "--no-png",
                 "--calibration", "none", *common])
    assert code == 0, capsys.readouterr().err
    report = json.loads((tmp_path / "lab2" / "room.report.json").read_text())
    assert report["config"]["calibration"]["file"] == "none"
    # ablate --compare scores both calibrations from one inference
    scores = tmp_path / "scores.json"
    code = main(["--quiet", "ablate", "--data", str(root), "--split", "val", "--limit", "2",
                 "--modes", "point_argmax,segment_mrf", "--calibration", str(out),
                 "--compare", "none", "--out", str(scores), *common])
    assert code == 0, capsys.readouterr().err
    both = json.loads(scores.read_text())
    assert both["calibration"]["file"] == str(out) and both["compare"]["calibration"]["file"] == "none"
    # a temperature never moves the argmax (and this file has no class biases)
    assert both["modes"]["point_argmax"]["confusion"] == both["compare"]["modes"][
        "point_argmax"]["confusion"]
    assert "== calibration none" in capsys.readouterr().out


def test_calibrate_command_errors_are_one_line(capsys, tmp_path, checkpoint):
    code = main(["calibrate", "--data", str(tmp_path), "--out", str(tmp_path / "c.json"),
                 "--model", str(checkpoint), "--etas", "2"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "etas must hold numbers in [0.0, 1.0]" in err
    assert not (tmp_path / "c.json").exists()
    code = main(["calibrate", "--data", str(tmp_path), "--out", str(tmp_path / "c.json"),
                 "--model", str(checkpoint), "--rules-folds", "1"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "rules_folds == 1, must be >= 2" in err
    assert not (tmp_path / "c.json").exists()
    code = main(["calibrate", "--data", str(tmp_path), "--out", str(tmp_path / "c.json"),
                 "--model", str(checkpoint), "--likelihood-weights", "0.5,2"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "likelihood_weights must hold numbers in [0.0, 1.0], got [2.0]" in err
    assert not (tmp_path / "c.json").exists()
    code = main(["calibrate", "--data", str(tmp_path), "--out", str(tmp_path / "c.json"),
                 "--model", str(tmp_path / "missing.pt")])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "missing.pt" in err
    code = main(["label", "x.ply", "--calibration", str(tmp_path / "missing.json")])
    err = capsys.readouterr().err
    assert code == 1 and "calibration file" in err and "does not exist" in err


def test_calibrator_is_a_scikit_learn_estimator():
    from sklearn.base import clone

    cal = Calibrator(lams=(0.0, 1.0), deltas=())
    copy = clone(cal)
    assert copy.get_params() == cal.get_params() and copy is not cal
    assert copy.set_params(etas=(0.5,)).etas == (0.5,)
    with pytest.raises(ValueError, match="Invalid parameter 'lamda'"):
        cal.set_params(lamda=1)
    assert not hasattr(cal, "calibration_")  # nothing fitted before fit()
