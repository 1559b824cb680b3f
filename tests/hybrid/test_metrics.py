"""hybrid.metrics: hand-computed matrices, scikit-learn as the reference, edge cases."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn import metrics as skm

from hybrid.metrics import (
    SegmentationScores,
    binned_calibration_error,
    calibrated_ece_reference,
    confusion_matrix,
    expected_calibration_error,
    segmentation_scores,
)

# rows = truth, columns = prediction
HAND = np.array([[5, 1, 0],
                 [2, 3, 1],
                 [0, 0, 4]])


def labels_for(matrix: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(y_true, y_pred) realising a confusion matrix, shuffled."""
    c = len(matrix)
    pairs = np.repeat(np.arange(c * c), matrix.ravel())
    np.random.default_rng(seed).shuffle(pairs)
    return pairs // c, pairs % c


def test_confusion_matrix_of_hand_labels():
    y_true, y_pred = labels_for(HAND)
    m = confusion_matrix(y_true, y_pred, n_classes=3)
    assert m.dtype == np.int64
    np.testing.assert_array_equal(m, HAND)


def test_scores_of_hand_matrix():
    s = segmentation_scores(HAND, class_names=["a", "b", "c"])
    # TP = 5, 3, 4; truth rows 6, 6, 4; predicted columns 7, 4, 5; total 16
    assert s.oacc == pytest.approx(12 / 16)
    np.testing.assert_allclose(s.acc, [5 / 6, 3 / 6, 4 / 4])
    assert s.macc == pytest.approx((5 / 6 + 1 / 2 + 1) / 3)
    np.testing.assert_allclose(s.precision, [5 / 7, 3 / 4, 4 / 5])
    np.testing.assert_allclose(s.recall, s.acc)
    np.testing.assert_allclose(s.iou, [5 / 8, 3 / 7, 4 / 5])
    assert s.miou == pytest.approx((5 / 8 + 3 / 7 + 4 / 5) / 3)
    np.testing.assert_allclose(s.f1, [10 / 13, 6 / 10, 8 / 9])
    assert s.macro_f == pytest.approx((10 / 13 + 6 / 10 + 8 / 9) / 3)
    assert s.micro_f == pytest.approx(12 / 16)
    np.testing.assert_array_equal(s.support, [6, 6, 4])
    assert s.present.all()
    assert s.class_names == ("a", "b", "c")


def test_doc_example_two_classes():
    s = segmentation_scores([[3, 1], [0, 4]])
    assert (s.oacc, s.miou) == pytest.approx((7 / 8, (3 / 4 + 4 / 5) / 2))
    assert s.class_names == ("0", "1")


@pytest.mark.filterwarnings("ignore::UserWarning")  # sklearn on single-label samples
@pytest.mark.parametrize("n", [1, 2, 31, 33, 1000])
@pytest.mark.parametrize("seed", [0, 1])
def test_agrees_with_sklearn(n, seed):
    rng = np.random.default_rng(seed)
    c = 6
    # classes 4 and 5 are rare and sometimes absent; a biased predictor
    y_true = rng.choice(c, size=n, p=[0.3, 0.3, 0.2, 0.15, 0.05, 0.0])
    y_pred = np.where(rng.random(n) < 0.7, y_true, rng.integers(0, c - 1, n))
    labels = np.arange(c)
    m = confusion_matrix(y_true, y_pred, c)
    np.testing.assert_array_equal(m, skm.confusion_matrix(y_true, y_pred, labels=labels))

    s = segmentation_scores(m)
    present = np.union1d(y_true, y_pred)
    np.testing.assert_array_equal(np.flatnonzero(s.present), present)
    p, r, f, support = skm.precision_recall_fscore_support(
        y_true, y_pred, labels=labels, zero_division=0)
    np.testing.assert_allclose(s.precision[present], p[present])
    np.testing.assert_allclose(s.recall[present], r[present])
    np.testing.assert_allclose(s.f1[present], f[present])
    np.testing.assert_array_equal(s.support, support)
    jac = skm.jaccard_score(y_true, y_pred, labels=labels, average=None, zero_division=0)
    np.testing.assert_allclose(s.iou[present], jac[present])
    assert s.miou == pytest.approx(jac[present].mean())
    assert s.oacc == pytest.approx(skm.accuracy_score(y_true, y_pred))
    assert s.micro_f == pytest.approx(skm.f1_score(y_true, y_pred, average="micro"))
    assert s.macro_f == pytest.approx(
        skm.f1_score(y_true, y_pred, labels=present, average="macro", zero_division=0))
    assert s.macc == pytest.approx(skm.balanced_accuracy_score(y_true, y_pred))


def test_class_absent_from_truth_and_prediction_is_left_out():
    m = np.array([[2, 1, 0], [0, 0, 0], [1, 0, 3]])  # class 1 only ever predicted
    m_absent = np.array([[2, 0, 1], [0, 0, 0], [1, 0, 3]])  # class 1 nowhere
    s, s_absent = segmentation_scores(m), segmentation_scores(m_absent)
    # predicted-only class: present, IoU 0, recall 0 by convention, not in mAcc
    assert s.present.tolist() == [True, True, True]
    assert s.iou[1] == 0 and s.recall[1] == 0 and s.precision[1] == 0
    assert s.miou == pytest.approx((2 / 4 + 0 + 3 / 4) / 3)
    assert s.macc == pytest.approx((2 / 3 + 3 / 4) / 2)
    # absent class: NaN per class, ignored by every mean
    assert s_absent.present.tolist() == [True, False, True]
    for values in (s_absent.iou, s_absent.precision, s_absent.recall, s_absent.f1):
        assert np.isnan(values[1])
    assert s_absent.miou == pytest.approx((2 / 4 + 3 / 5) / 2)
    assert s_absent.macro_f == pytest.approx((4 / 6 + 6 / 8) / 2)


def test_ignore_index_drops_unlabeled_truth():
    y_true = np.array([0, -1, 1, 1, -1, 2])
    y_pred = np.array([0, 2, 1, 0, 1, 2])
    m = confusion_matrix(y_true, y_pred, 3)
    np.testing.assert_array_equal(m, [[1, 0, 0], [1, 1, 0], [0, 0, 1]])
    m255 = confusion_matrix(np.where(y_true < 0, 255, y_true), y_pred, 3, ignore_index=255)
    np.testing.assert_array_equal(m255, m)


def test_empty_matrix_gives_nan_summaries():
    s = segmentation_scores(np.zeros((3, 3), dtype=int))
    assert np.isnan(s.oacc) and np.isnan(s.miou) and np.isnan(s.macc)
    assert not s.present.any()
    np.testing.assert_array_equal(confusion_matrix([], [], 3), np.zeros((3, 3)))


def test_float_and_bool_inputs_are_accepted():
    np.testing.assert_array_equal(confusion_matrix([0.0, 1.0], [True, True], 2), [[0, 1], [0, 1]])
    s = segmentation_scores(HAND.astype(float))
    assert s.oacc == pytest.approx(0.75)


def test_to_dict_is_json_ready():
    m = np.array([[2, 0, 1], [0, 0, 0], [1, 0, 3]])
    d = segmentation_scores(m, class_names=["wall", "floor", "door"]).to_dict()
    text = json.dumps(d)  # no numpy types, no NaN
    assert "NaN" not in text
    assert d["iou"]["floor"] is None
    assert d["iou"]["wall"] == pytest.approx(0.5)
    assert d["present"] == {"wall": True, "floor": False, "door": True}
    assert d["class_names"] == ["wall", "floor", "door"]
    assert d["oacc"] == pytest.approx(5 / 7)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=1, max_size=60))
def test_score_invariants(pairs):
    y_true, y_pred = np.array(pairs).T
    m = confusion_matrix(y_true, y_pred, 5)
    assert m.sum() == len(pairs)
    s = segmentation_scores(m)
    assert isinstance(s, SegmentationScores)
    for value in (s.oacc, s.macc, s.miou, s.micro_f, s.macro_f):
        assert 0.0 <= value <= 1.0
    assert s.micro_f == pytest.approx(s.oacc)
    present = s.present
    assert (s.iou[present] <= s.f1[present] + 1e-12).all()  # IoU = F/(2-F) <= F
    assert (s.iou[present] <= np.minimum(s.precision, s.recall)[present] + 1e-12).all()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([0, 1], [0], 2), "same length"),
        (([0, 1], [0, 1], 0), "n_classes == 0, must be >= 1"),
        (([0, 3], [0, 1], 3), r"y_true holds labels in \[0, 3\].*n_classes=3"),
        (([0, 1], [0, -1], 3), r"y_pred holds labels in \[-1, 0\]"),
        (([0.5, 1], [0, 1], 2), "y_true must hold integer"),
        (([0, 1], ["a", "b"], 2), "y_pred must hold integer class indices, got dtype"),
        (([[0, 1]], [[0, 1]], 2), r"y_true must be 1-D .* got shape \(1, 2\)"),
    ],
)
def test_confusion_matrix_rejects_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        confusion_matrix(*args)


def test_confusion_matrix_needs_an_integer_class_count():
    with pytest.raises(TypeError, match="n_classes must be an instance of int, not float"):
        confusion_matrix([0, 1], [0, 1], 1.5)


@pytest.mark.parametrize(
    ("matrix", "names", "match"),
    [
        (np.zeros((2, 3)), None, r"square .* got shape \(2, 3\)"),
        (np.zeros((0, 0)), None, "non-empty square"),
        (np.array([[1.5, 0], [0, 1]]), None, "integer counts"),
        (np.array([["a"]]), None, "integer counts"),
        (np.array([[1, -1], [0, 1]]), None, "negative counts"),
        (np.eye(2, dtype=int), ["a"], "class_names has 1 names for a 2x2"),
    ],
)
def test_segmentation_scores_rejects_bad_input(matrix, names, match):
    with pytest.raises(ValueError, match=match):
        segmentation_scores(matrix, class_names=names)


def test_ece_of_hand_computed_bins():
    probs = [[0.9, 0.1, 0.0], [0.1, 0.8, 0.1], [0.6, 0.4, 0.0], [0.3, 0.0, 0.7], [0.5, 0.5, 0.0]]
    labels = [0, 0, 0, 2, -1]
    # 5 bins of width 0.2; confidences 0.9 (right), 0.8 (wrong, on an edge: bin (0.6, 0.8]),
    # 0.6 (right, bin (0.4, 0.6]), 0.7 (right); the last sample is ignored
    # |1 - 0.9| * 1/4 + |0.5 - 0.75| * 2/4 + |1 - 0.6| * 1/4 = 0.025 + 0.125 + 0.1
    assert expected_calibration_error(probs, labels, n_bins=5) == pytest.approx(0.25)
    # one bin: |accuracy - mean confidence| = |3/4 - 3/4|
    assert expected_calibration_error(probs, labels, n_bins=1) == pytest.approx(0.0)


def test_ece_of_perfect_and_of_overconfident_predictions():
    assert expected_calibration_error(np.eye(3), [0, 1, 2]) == 0.0
    assert expected_calibration_error(np.eye(3), [1, 2, 0]) == 1.0
    assert np.isnan(expected_calibration_error(np.eye(2), [-1, -1]))


def test_calibrated_ece_reference_against_enumerated_outcomes():
    # two samples at confidence 0.5, one bin: k right answers of 2 give |k - 1| / 2, so the
    # ECE is 0.5 with probability 1/2 (k = 0 or 2) and 0 otherwise: mean 0.25
    mean, p95 = calibrated_ece_reference([0.5, 0.5], n_bins=1, n_draws=40_000)
    assert mean == pytest.approx(0.25, abs=0.01) and p95 == 0.5
    # one sample at 0.8, 5 bins: ECE |1 - 0.8| = 0.2 (p 0.8) or 0.8 (p 0.2): mean 0.32
    mean, p95 = calibrated_ece_reference([0.8], n_bins=5, n_draws=40_000)
    assert mean == pytest.approx(0.32, abs=0.01) and p95 == pytest.approx(0.8)
    assert calibrated_ece_reference([1.0, 0.0, 1.0]) == (0.0, 0.0)
    assert all(np.isnan(calibrated_ece_reference([])))
    # the bias falls with the sample count
    few = calibrated_ece_reference(np.full(20, 0.7))[0]
    many = calibrated_ece_reference(np.full(2000, 0.7))[0]
    assert many < few / 4
    for bad, match in (({"n_bins": 0}, "n_bins"), ({"n_draws": 0}, "n_draws")):
        with pytest.raises(ValueError, match=match):
            calibrated_ece_reference([0.5], **bad)
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        calibrated_ece_reference([1.5])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 40), st.integers(1, 20))
def test_ece_matches_per_bin_loop(seed, n, n_bins):
    rng = np.random.default_rng(seed)
    probs = rng.dirichlet(np.ones(4), n)
    labels = rng.integers(0, 4, n)
    conf, right = probs.max(axis=1), probs.argmax(axis=1) == labels
    expected = 0.0
    for b in range(n_bins):
        lo, hi = b / n_bins, (b + 1) / n_bins
        inside = (conf > lo) & (conf <= hi) if b else conf <= hi
        if inside.any():
            expected += inside.mean() * abs(right[inside].mean() - conf[inside].mean())
    assert expected_calibration_error(probs, labels, n_bins) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("probs", "labels", "kwargs", "match"), [
    (np.ones(3), [0, 0, 0], {}, r"probs must have shape \(n_samples, n_classes\)"),
    (np.ones((2, 2)) / 2, [0, 0, 0], {}, "one row per label"),
    ([[0.5, 1.5]], [0], {}, r"probabilities in \[0, 1\]"),
    ([[0.5, 0.5]], [2], {}, r"labels lie in \[2, 2\] but probs has 2 classes"),
    ([[0.5, 0.5]], [0], {"n_bins": 0}, "n_bins must be a positive integer"),
    ([[0.5, 0.5]], [0.5], {}, "integer class indices"),
])
def test_ece_rejects_bad_input(probs, labels, kwargs, match):
    with pytest.raises(ValueError, match=match):
        expected_calibration_error(probs, labels, **kwargs)


def test_binned_ece_pools_rooms_like_the_whole():
    rng = np.random.default_rng(5)
    probs = rng.dirichlet(np.ones(3), 50)
    labels = rng.integers(0, 3, 50)
    conf, right = probs.max(axis=1), probs.argmax(axis=1) == labels
    assert binned_calibration_error(conf, right) == pytest.approx(
        expected_calibration_error(probs, labels))
    assert np.isnan(binned_calibration_error([], []))
    with pytest.raises(ValueError, match="same length, got 2 and 1"):
        binned_calibration_error([0.5, 0.5], [True])
    with pytest.raises(ValueError, match="n_bins must be a positive integer"):
        binned_calibration_error([0.5], [True], n_bins=2.5)
