"""Per-class decision biases: hand values, the confusion of decision units, and the
coordinate ascent against brute force over the grid."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hybrid.calibration import apply_class_bias, fit_class_bias
from hybrid.calibration.bias import (
    STEP_GAIN,
    check_class_bias,
    shrink_class_bias,
    unit_confusion,
)
from hybrid.metrics import segmentation_scores


def test_apply_class_bias_hand_values():
    # exp(b) = 2 doubles class 1's odds: 0.6 : 0.8
    np.testing.assert_allclose(apply_class_bias([[0.6, 0.4]], [0.0, np.log(2.0)]),
                               [[0.6 / 1.4, 0.8 / 1.4]])
    # only differences of the biases matter
    np.testing.assert_allclose(apply_class_bias([[0.6, 0.4]], [1.0, 1.0 + np.log(2.0)]),
                               [[0.6 / 1.4, 0.8 / 1.4]])


def test_no_bias_is_identity_and_dtype_and_zeros_are_kept():
    p = np.array([[0.7, 0.2, 0.1]], np.float32)
    assert apply_class_bias(p, None) is p
    assert apply_class_bias(p, [0.0, 0.0, 0.0]) is p
    assert apply_class_bias(p, [0.0, 2.0, 0.0]).dtype == np.float32
    np.testing.assert_array_equal(apply_class_bias([[0.0, 1.0]], [3.0, 0.0]), [[0.0, 1.0]])
    np.testing.assert_array_equal(apply_class_bias([[0.0, 0.0]], [3.0, 0.0]), [[0.0, 0.0]])


def test_unit_confusion_hand_computed():
    scores = np.log([[0.6, 0.4], [0.3, 0.7], [0.55, 0.45]])
    truth = np.array([[5, 1], [0, 4], [1, 3]])   # unit 2 is mostly class 1
    # no bias: units 0, 2 -> class 0, unit 1 -> class 1
    np.testing.assert_array_equal(unit_confusion(scores, truth, np.zeros(2)), [[6, 0], [4, 4]])
    # +0.3 on class 1 moves unit 2 (log 0.45 + 0.3 > log 0.55), not unit 0
    np.testing.assert_array_equal(unit_confusion(scores, truth, np.array([0.0, 0.3])),
                                  [[5, 1], [1, 7]])


def test_fit_reaches_the_brute_force_optimum_of_two_classes():
    rng = np.random.default_rng(0)
    # a rare class 1 that the model under-scores: its units' margin log p0 - log p1 is
    # about 0.4 (wrongly class 0), the common class's about 1.6
    n = 200
    rare = rng.random(n) < 0.2
    margin = rng.normal(0.0, 0.3, n) + np.where(rare, 0.4, 1.6)
    scores = np.stack([margin, np.zeros(n)], axis=1)
    truth = np.zeros((n, 2), np.int64)
    truth[np.arange(n), rare.astype(int)] = rng.integers(5, 50, n)
    grid = np.arange(-2.0, 2.01, 0.25)
    bias, before, after = fit_class_bias(scores, truth, grid, passes=10)

    def miou(b):
        return segmentation_scores(unit_confusion(scores, truth, np.asarray(b))).miou

    brute = max(miou(b) for b in itertools.product(grid, grid))
    assert before == pytest.approx(miou([0.0, 0.0]))
    assert after == pytest.approx(miou(bias)) and after > before + 0.05
    assert after == pytest.approx(brute, abs=STEP_GAIN)
    assert bias[1] - bias[0] > 0   # the rare class gets the head start


def test_single_point_units_score_as_their_histograms():
    rng = np.random.default_rng(1)
    scores = np.log(rng.dirichlet(np.ones(3), 50))
    labels = rng.integers(0, 3, 50)
    bias = np.array([0.2, -0.1, 0.4])
    np.testing.assert_array_equal(unit_confusion(scores, labels, bias),
                                  unit_confusion(scores, np.eye(3, dtype=np.int64)[labels], bias))
    fitted = fit_class_bias(scores, labels, [-0.5, 0.0, 0.5])
    np.testing.assert_array_equal(fitted[0], fit_class_bias(
        scores, np.eye(3, dtype=np.int64)[labels], [-0.5, 0.0, 0.5])[0])


def test_fit_ends_at_a_coordinate_wise_optimum_of_the_grid():
    rng = np.random.default_rng(3)
    n, c = 300, 4
    scores = np.log(rng.dirichlet(np.ones(c) * 0.7, n))
    truth = rng.multinomial(20, [0.55, 0.25, 0.15, 0.05], n)
    grid = np.array([-1.0, -0.5, 0.0, 0.5, 1.0, 1.5])
    bias, before, after = fit_class_bias(scores, truth, grid, passes=50)
    assert after >= before
    for k, value in itertools.product(range(c), grid):
        trial = bias.copy()
        trial[k] = value
        assert segmentation_scores(unit_confusion(scores, truth, trial)).miou \
            <= after + STEP_GAIN + 1e-12


def test_a_single_pass_changes_each_class_at_most_once_per_value():
    scores = np.log([[0.6, 0.4], [0.55, 0.45]])
    truth = np.array([[0, 10], [0, 10]])   # everything is class 1
    bias, before, after = fit_class_bias(scores, truth, [0.0, 1.0], passes=1)
    assert before == 0.0 and after == 1.0
    np.testing.assert_array_equal(bias, [0.0, 1.0])


def _noisy_units(seed: int, n: int = 400, c: int = 4):
    rng = np.random.default_rng(seed)
    truth = rng.multinomial(20, [0.6, 0.25, 0.1, 0.05], n)
    scores = np.log(rng.dirichlet(np.ones(c), n)) + 0.5 * np.log(truth + 1)
    return scores, truth, rng.integers(0, 10, n)


def test_shrinkage_is_the_best_cross_validated_scale_of_the_fit():
    scores, truth, groups = _noisy_units(5)
    grid, shrinkages = np.arange(-1.0, 1.01, 0.5), [0.0, 0.5, 1.0]
    result = shrink_class_bias(scores, truth, groups, grid, shrinkages)
    # the folds by hand: rooms of even and odd index
    fold = groups % 2
    held_out = {v: np.zeros((4, 4), np.int64) for v in shrinkages}
    for k in (0, 1):
        bias_k, _, _ = fit_class_bias(scores[fold != k], truth[fold != k], grid)
        for v in shrinkages:
            held_out[v] += unit_confusion(scores[fold == k], truth[fold == k], v * bias_k)
    cv = {v: segmentation_scores(m).miou for v, m in held_out.items()}
    assert result["cv_miou"] == pytest.approx(cv)
    assert result["shrinkage"] == max(shrinkages, key=lambda v: (round(cv[v], 12), -v))
    full, before, _ = fit_class_bias(scores, truth, grid)
    np.testing.assert_array_equal(result["fitted"], full)
    np.testing.assert_allclose(result["bias"], result["shrinkage"] * full)
    assert result["miou_before"] == pytest.approx(before)
    assert result["miou_after"] == pytest.approx(
        segmentation_scores(unit_confusion(scores, truth, result["bias"])).miou)


def test_one_room_cannot_be_cross_validated_and_keeps_the_full_fit():
    scores, truth, _ = _noisy_units(6, n=60)
    result = shrink_class_bias(scores, truth, np.zeros(60, int), [-0.5, 0.0, 0.5], [0.0, 0.5])
    assert result["shrinkage"] == 1.0 and result["cv_miou"] == {}
    np.testing.assert_array_equal(result["bias"], result["fitted"])


@pytest.mark.parametrize(("bias", "match"), [
    ("0.5", "class_bias must be a list of finite numbers"),
    ([0.5, True], "must be a list of finite numbers"),
    ([0.5, float("nan")], "must be a list of finite numbers"),
    ([0.5, 1.0, 2.0], "class_bias has 3 values for the model's 2 classes"),
])
def test_bad_biases_are_refused(bias, match):
    with pytest.raises(ValueError, match=match):
        check_class_bias(bias, 2)


def test_good_biases_pass():
    assert check_class_bias(None, 2) is None
    np.testing.assert_array_equal(check_class_bias([1, 0.5], 2), [1.0, 0.5])
