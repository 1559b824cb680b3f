"""The likelihood scene scoring against hand-computed rates and posteriors."""

from __future__ import annotations

import numpy as np
import pytest

from rules import SceneLikelihood, detected

ELEMENTS, SCENES = ["bed", "board"], ["bedroom", "office"]
# bedroom rooms: {bed}, {bed}; office rooms: {bed, board}, {board}
PRESENT = np.array([[1, 0], [1, 0], [1, 1], [0, 1]], bool)
LABELS = [0, 0, 1, 1]


def test_rates_are_smoothed_detection_frequencies():
    model = SceneLikelihood(smoothing=1.0).fit(PRESENT, LABELS, ELEMENTS, SCENES)
    # (detected + 1) / (rooms + 2)
    np.testing.assert_allclose(model.detection_rates_, [[3 / 4, 1 / 4], [2 / 4, 3 / 4]])
    np.testing.assert_array_equal(model.n_samples_, [2, 2])
    model = SceneLikelihood(smoothing=0.5).fit(PRESENT, LABELS, ELEMENTS, SCENES)
    np.testing.assert_allclose(model.detection_rates_, [[2.5 / 3, 0.5 / 3], [1.5 / 3, 2.5 / 3]])
    # a scene without rooms: no evidence either way
    model = SceneLikelihood().fit(PRESENT, [0, 0, 0, 0], ELEMENTS, SCENES)
    np.testing.assert_allclose(model.detection_rates_[1], [0.5, 0.5])


def test_posterior_by_hand():
    model = SceneLikelihood(weight=1.0).fit(PRESENT, LABELS, ELEMENTS, SCENES)
    # board seen, bed not: bedroom 0.6 * (1 - 3/4) * 1/4 = 0.0375, office 0.4 * 2/4 * 3/4 = 0.15
    c = model.correct([0.6, 0.4], {"board"})
    assert (c.scene, c.model_scene, c.changed, c.scoring) == ("office", "bedroom", True,
                                                              "likelihood")
    np.testing.assert_allclose(c.posterior, [0.0375 / 0.1875, 0.15 / 0.1875])
    np.testing.assert_allclose(model.predict_proba([[0.6, 0.4]], [[0, 1]]), [c.posterior])
    assert c.candidates == ("office", "bedroom") and c.margin == pytest.approx(0.2)
    assert c.fired == () and c.scores == ()
    # the strongest evidence first: board x3 (3/4 against 1/4), bed absent x2 (2/4 : 1/4)
    assert c.explanation.startswith("bedroom → office: board seen (×3.0), bed not seen (×2.0)")
    # w = 0.5: bedroom 0.6 * 0.0625^0.5 = 0.15, office 0.4 * 0.375^0.5 = 0.2449
    half = model.set_params(weight=0.5).correct([0.6, 0.4], {"board"})
    office = 0.4 * 0.375 ** 0.5
    np.testing.assert_allclose(half.posterior, [0.15 / (0.15 + office), office / (0.15 + office)])
    # bed seen, board not: bedroom 0.6 * 3/4 * 3/4, office 0.4 * 2/4 * 1/4: bedroom kept
    kept = model.set_params(weight=1.0).correct([0.6, 0.4], {"bed"})
    assert kept.scene == "bedroom" and not kept.changed
    assert kept.explanation.startswith("bedroom kept over office: board not seen (×3.0)")
    off = model.set_params(weight=0.0).correct([0.3, 0.7], {"bed"})
    assert off.scene == "office" and "off (w=0)" in off.explanation


def test_predict_matches_correct_and_keeps_the_model_on_ties():
    model = SceneLikelihood(weight=0.75).fit(PRESENT, LABELS, ELEMENTS, SCENES)
    probs = np.array([[0.6, 0.4], [0.3, 0.7], [0.55, 0.45], [0.9, 0.1]])
    present = np.array([[0, 1], [1, 0], [1, 1], [0, 0]], bool)
    expected = [SCENES.index(model.correct(p, x).scene) for p, x in zip(probs, present, strict=True)]
    np.testing.assert_array_equal(model.predict(probs, present), expected)
    flat = SceneLikelihood.from_rates([[0.5, 0.5], [0.5, 0.5]], ELEMENTS, SCENES, weight=1.0)
    np.testing.assert_array_equal(flat.predict([[0.5, 0.5], [0.4, 0.6]], [[1, 0], [0, 1]]), [0, 1])
    tie = flat.correct([0.5, 0.5], {"bed"})
    assert (tie.scene, tie.changed) == ("bedroom", False)
    assert tie.explanation == ("bedroom kept over office (posterior 0.50 against office's 0.50; "
                               "model 0.50 / 0.50, w=1)")


def test_from_rates_checks_shape_and_range():
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        SceneLikelihood.from_rates([[0.5, 0.5, 0.5]], ELEMENTS, SCENES)
    with pytest.raises(ValueError, match="strictly between 0 and 1"):
        SceneLikelihood.from_rates([[0.5, 1.0], [0.5, 0.5]], ELEMENTS, SCENES)
    with pytest.raises(ValueError, match="weight == 2"):
        SceneLikelihood.from_rates([[0.5, 0.5], [0.5, 0.5]], ELEMENTS, SCENES, weight=2)
    model = SceneLikelihood().fit(PRESENT, LABELS, ELEMENTS, SCENES)
    with pytest.raises(ValueError, match=r"present must have shape \(n_rooms, 2\)"):
        model.log_likelihood([[1, 0, 1]])



def test_detection_is_a_fraction_of_the_points_at_every_density():
    counts = np.array([[400, 60, 0, 19540], [4000, 600, 40, 195360]])  # 20k and 200k points
    # 0.3 % of the points: 60 of 20k and 600 of 200k alike; 40 of 200k is 0.02 %
    np.testing.assert_array_equal(detected(counts, 0.003), [[1, 1, 0, 1], [1, 1, 0, 1]])
    np.testing.assert_array_equal(detected(counts[0], 0.0), [1, 1, 0, 1])  # no point, no element
    with pytest.raises(ValueError, match="min_fraction == 2"):
        detected(counts, 2)
    with pytest.raises(ValueError, match="non-negative counts"):
        detected([[-1, 2]], 0.1)
