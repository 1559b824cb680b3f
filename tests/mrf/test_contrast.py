"""Contrast-sensitive edge factors against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mrf


def test_beta_is_half_inverse_mean_squared_colour_difference():
    colors = np.array([[10, 20, 30], [13, 24, 30], [10, 20, 42]], float)
    edges = [[0, 1], [0, 2], [1, 2]]
    # squared differences: 9 + 16 = 25, 144, 9 + 16 + 144 = 169; mean 338 / 3
    assert mrf.contrast_beta(colors, edges) == pytest.approx(3 / (2 * 338))


def test_beta_of_flat_colours_or_no_edges_is_zero():
    assert mrf.contrast_beta(np.ones((3, 3)), [[0, 1], [1, 2]]) == 0.0
    assert mrf.contrast_beta(np.ones((3, 3)), np.empty((0, 2))) == 0.0


def test_factors_combine_contact_colour_and_normal_angle():
    colors = np.array([[0, 0, 0], [0, 0, 0], [30, 40, 0], [30, 40, 0]], float)
    normals = np.array([[0, 0, 1], [0, 0, -2], [0, 0.6, 0.8], [0, 0, 1]], float)
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    contact = np.array([4.0, 2.0, 1.0])
    # d^2 = 0, 2500, 0 -> beta = 1 / (2 * 2500 / 3) = 3 / 5000
    # |cos| = 1 (sign-free, length-free), 0.8, 0.8
    raw = np.array([4 * 1 * 1, 2 * np.exp(-1.5) * 0.8, 1 * 1 * 0.8])
    got = mrf.contrast_weights(edges, colors, normals, contact)
    np.testing.assert_allclose(got, raw / raw.mean(), rtol=1e-12)
    assert got.mean() == pytest.approx(1.0)


def test_given_beta_and_single_factors():
    colors = np.array([[0, 0, 0], [1, 0, 0], [3, 0, 0]], float)
    edges = [[0, 1], [1, 2]]
    got = mrf.contrast_weights(edges, colors, beta=0.5)
    raw = np.exp([-0.5, -2.0])
    np.testing.assert_allclose(got, raw / raw.mean())
    # beta 0: colour ignored, only the normal angle is left
    normals = [[1, 0, 0], [1, 0, 0], [0, 1, 0]]
    np.testing.assert_allclose(mrf.contrast_weights(edges, colors, normals, beta=0.0), [2, 0])
    np.testing.assert_allclose(mrf.contrast_weights(edges, normals=normals), [2, 0])


def test_all_zero_factors_and_empty_graph():
    got = mrf.contrast_weights([[0, 1]], normals=[[1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(got, [0.0])
    assert mrf.contrast_weights(np.empty((0, 2)), np.zeros((2, 3))).shape == (0,)


def test_factors_feed_pairwise_weights_unchanged():
    # mean 1 already, so pairwise_weights' contact normalisation keeps them; lam and the
    # gate apply on top
    rng = np.random.default_rng(3)
    colors = rng.uniform(0, 255, (6, 3))
    normals = np.repeat([[0, 0, 1.0]], 6, axis=0)
    normals[5] = [1, 0, 0]
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]])
    factors = mrf.contrast_weights(edges, colors, contact=rng.integers(1, 9, 5))
    weights = mrf.pairwise_weights(normals, edges, lam=0.7, eta=0.8, contact=factors)
    np.testing.assert_allclose(weights, 0.7 * factors * [1, 1, 1, 1, 0])


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 12))
def test_factors_are_nonnegative_mean_one_and_shift_invariant(seed, n_edges):
    rng = np.random.default_rng(seed)
    colors = rng.uniform(0, 255, (8, 3))
    edges = rng.choice(8, size=(n_edges, 2), replace=True)
    edges = edges[edges[:, 0] != edges[:, 1]]
    got = mrf.contrast_weights(edges, colors)
    assert (got >= 0).all()
    if len(edges):
        assert got.mean() == pytest.approx(1.0)
    # a common colour offset changes no difference
    np.testing.assert_allclose(mrf.contrast_weights(edges, colors + 17.0), got)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({}, "needs colors or normals"),
    ({"colors": np.zeros((3, 3)), "normals": np.zeros((2, 3))}, "colors has 3 rows but normals has 2"),
    ({"colors": np.zeros((2, 3))}, r"edges index nodes in \[0, 2\] but there are 2"),
    ({"colors": np.zeros((3, 2))}, r"colors must have shape \(n_nodes, 3\)"),
    ({"colors": np.full((3, 3), np.nan)}, "NaN or infinite"),
    ({"colors": np.zeros((3, 3)), "beta": -1.0}, "beta must be a finite number >= 0"),
    ({"colors": np.zeros((3, 3)), "contact": [1.0, -1.0]}, "contact must be >= 0"),
    ({"colors": np.zeros((3, 3)), "contact": [1.0]}, "contact has 1 values but there are 2"),
])
def test_bad_input_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mrf.contrast_weights([[0, 1], [1, 2]], **kwargs)


def test_beta_refuses_bad_colours():
    with pytest.raises(ValueError, match=r"colors must have shape \(n_nodes, 3\)"):
        mrf.contrast_beta(np.zeros(3), [[0, 1]])
