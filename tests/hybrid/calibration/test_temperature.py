"""Temperature scaling: hand values, invariants, and recovery of a known temperature."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import softmax

from hybrid.calibration import apply_temperature, fit_temperature, temperature_nll


def test_apply_temperature_hand_values():
    # T = 2: square roots renormalised; T = 0.5: squares renormalised
    np.testing.assert_allclose(apply_temperature([0.64, 0.36], 2.0), [0.8 / 1.4, 0.6 / 1.4])
    np.testing.assert_allclose(apply_temperature([[0.8, 0.2]], 0.5), [[0.64 / 0.68, 0.04 / 0.68]])


def test_temperature_one_is_identity_and_dtype_is_kept():
    p = np.array([[0.7, 0.2, 0.1]], np.float32)
    assert apply_temperature(p, 1.0) is p
    assert apply_temperature(p, 3.0).dtype == np.float32
    # float32 rows are scaled in float32, to float32 rounding of the float64 result
    rows = np.random.default_rng(1).dirichlet(np.full(15, 0.3), 500)
    exact = apply_temperature(rows, 0.9)
    np.testing.assert_allclose(apply_temperature(rows.astype(np.float32), 0.9), exact,
                               atol=1e-6)
    assert apply_temperature(rows.astype(np.float16), 0.9).dtype == np.float16
    # a zero stays zero, the row still sums to 1
    np.testing.assert_array_equal(apply_temperature([0.0, 1.0], 4.0), [0.0, 1.0])
    np.testing.assert_array_equal(apply_temperature([[0.0, 0.0]], 4.0), [[0.0, 0.0]])


def test_scaling_log_probabilities_equals_scaling_logits():
    rng = np.random.default_rng(2)
    logits = rng.normal(size=(20, 5)) * 3
    np.testing.assert_allclose(apply_temperature(softmax(logits, axis=1), 1.7),
                               softmax(logits / 1.7, axis=1), rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20))
def test_argmax_and_row_sums_are_kept(seed, temperature):
    probs = np.random.default_rng(seed).dirichlet(np.ones(6), 30)
    scaled = apply_temperature(probs, temperature)
    np.testing.assert_allclose(scaled.sum(axis=1), 1.0)
    np.testing.assert_array_equal(scaled.argmax(axis=1), probs.argmax(axis=1))


def test_fit_recovers_the_overconfidence_factor():
    # labels drawn from softmax(z); the "model" reports softmax(3 z): T = 3 undoes it
    rng = np.random.default_rng(0)
    logits = rng.normal(size=(20000, 4)) * 1.5
    true = softmax(logits, axis=1)
    labels = (rng.random((20000, 1)) > np.cumsum(true, axis=1)).sum(axis=1)
    model = softmax(3 * logits, axis=1)
    fitted = fit_temperature(model, labels)
    assert fitted == pytest.approx(3.0, rel=0.05)
    grid = np.linspace(0.5, 6, 56)
    nll = [temperature_nll(model, labels, t) for t in grid]
    assert temperature_nll(model, labels, fitted) <= min(nll) + 1e-9
    assert temperature_nll(model, labels, fitted) < temperature_nll(model, labels, 1.0)


def test_fit_without_samples_keeps_one():
    assert fit_temperature(np.empty((0, 3)), np.empty(0, np.int64)) == 1.0


@pytest.mark.parametrize(("probs", "labels", "match"), [
    (np.ones(3) / 3, [0, 0, 0], r"probs must have shape \(n_samples, n_classes\)"),
    (np.ones((2, 3)) / 3, [0], r"got \(2, 3\) and \(1,\)"),
    (np.ones((2, 3)) / 3, [0, 3], r"class indices in \[0, 3\)"),
    (np.ones((2, 3)) / 3, [0.0, 1.0], r"class indices in \[0, 3\)"),
])
def test_fit_rejects_bad_input(probs, labels, match):
    with pytest.raises(ValueError, match=match):
        fit_temperature(probs, labels)


@pytest.mark.parametrize("temperature", [0.0, -1.0, float("nan"), float("inf")])
def test_apply_rejects_bad_temperature(temperature):
    with pytest.raises(ValueError, match="temperature must be a finite number > 0"):
        apply_temperature([0.5, 0.5], temperature)
