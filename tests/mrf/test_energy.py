"""Energy terms: geometric-mean unaries, gated Potts weights, the energy itself."""

from __future__ import annotations

import numpy as np
import pytest

import mrf


def _unary_oracle(probs, ids, n_segments, floor):
    # one segment at a time, straight from the definition
    unary = np.zeros((n_segments, probs.shape[1]))
    for v in range(n_segments):
        members = probs[ids == v]
        if len(members):
            unary[v] = -np.log(np.maximum(members, floor)).mean(axis=0)
    return unary


@pytest.mark.parametrize("n_points", [1, 2, 31, 33, 500])
def test_unary_matches_per_segment_oracle(n_points):
    rng = np.random.default_rng(n_points)
    probs = rng.dirichlet(np.ones(4), n_points)
    probs[rng.random(probs.shape) < 0.1] = 0.0  # exercise the floor
    ids = rng.integers(-1, 7, n_points)
    ids[0] = 6  # at least one real segment, and the top id present
    got = mrf.unary_from_point_probs(probs, ids, floor=1e-4)
    np.testing.assert_allclose(got, _unary_oracle(probs, ids, 7, 1e-4), rtol=1e-12, atol=1e-12)


def test_unary_is_negative_log_geometric_mean():
    probs = np.array([[0.2, 0.8], [0.8, 0.2], [0.5, 0.5]])
    got = mrf.unary_from_point_probs(probs, [0, 0, 0])
    expected = -np.log([(0.2 * 0.8 * 0.5) ** (1 / 3)] * 2)  # geometric means
    np.testing.assert_allclose(got[0], expected)


def test_unary_floor_ignored_points_and_empty_segments():
    probs = np.array([[0.0, 1.0], [0.25, 0.75], [1.0, 0.0]])
    got = mrf.unary_from_point_probs(probs, [0, -1, 2], floor=1e-3, n_segments=4)
    np.testing.assert_allclose(got, [[-np.log(1e-3), 0.0], [0, 0], [0, -np.log(1e-3)], [0, 0]])
    assert not np.signbit(got).any()  # no -0.0 in empty rows


@pytest.mark.parametrize(("probs", "ids", "kwargs", "match"), [
    (np.ones(3), [0, 0, 0], {}, r"probs must have shape \(n_points, n_classes\)"),
    (np.ones((3, 0)), [0, 0, 0], {}, "at least one class"),
    ([[0.5, np.nan]], [0], {}, "NaN or infinite"),
    ([[-0.1, 1.0]], [0], {}, r"probabilities in \[0, 1\]"),
    ([[0.5, 1.5]], [0], {}, "apply a softmax"),
    ([[0.5, 0.5]], [0, 1], {}, "segment_ids has 2 entries but probs has 1"),
    ([[0.5, 0.5]], [-2], {}, "or -1 for ignored points"),
    ([[0.5, 0.5]], [0.5], {}, "must hold integers"),
    ([[0.5, 0.5]], [-1], {}, "has no segment"),
    ([[0.5, 0.5]], [3], {"n_segments": 2}, "raise n_segments to at least 4"),
    ([[0.5, 0.5]], [0], {"n_segments": 0}, "n_segments == 0, must be >= 1"),
    ([[0.5, 0.5]], [0], {"floor": 0.0}, "floor == 0.0, must be > 0"),
    ([[0.5, 0.5]], [0], {"floor": 2.0}, "floor == 2.0, must be <= 1"),
    ([["a", "b"]], [0], {}, "probs must be numeric"),
])
def test_unary_rejects_bad_input(probs, ids, kwargs, match):
    with pytest.raises(ValueError, match=match):
        mrf.unary_from_point_probs(probs, ids, **kwargs)


def test_pairwise_gate_is_sign_free_and_thresholded():
    normals = np.array([[0, 0, 1.0], [0, 0, -2.0], [1, 0, 0], [0.6, 0, 0.8], [0, 0, 0]])
    edges = np.array([[0, 1], [0, 2], [0, 3], [2, 3], [0, 4]])
    # |cos|: 1 (antiparallel, scaled), 0, 0.8 (not > 0.8), 0.6, 0 (zero normal)
    np.testing.assert_allclose(mrf.pairwise_weights(normals, edges, lam=2.0, eta=0.8),
                               [2.0, 0, 0, 0, 0])
    np.testing.assert_allclose(mrf.pairwise_weights(normals, edges, lam=2.0, eta=0.5),
                               [2.0, 0, 2.0, 2.0, 0])
    assert not mrf.pairwise_weights(normals, edges, eta=1.0).any()


def test_pairwise_contact_counts_are_normalised_to_mean_one():
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    edges = np.array([[0, 1], [1, 2], [2, 3]])
    got = mrf.pairwise_weights(normals, edges, lam=0.5, contact=[1, 2, 3])
    np.testing.assert_allclose(got, 0.5 * np.array([1, 2, 3]) / 2.0)
    assert not mrf.pairwise_weights(normals, edges, contact=[0, 0, 0]).any()
    assert mrf.pairwise_weights(normals, np.empty((0, 2)), contact=[]).shape == (0,)


@pytest.mark.parametrize(("normals", "edges", "kwargs", "match"), [
    (np.ones((3, 2)), [[0, 1]], {}, r"normals must have shape \(n_nodes, 3\)"),
    ([[0, 0, np.inf], [0, 0, 1]], [[0, 1]], {}, "normals has 1 NaN or infinite"),
    (np.ones((2, 3)), [[0, 2]], {}, r"edges index nodes in \[0, 2\] but there are 2 nodes"),
    (np.ones((2, 3)), [[1, 1]], {}, "self-loop"),
    (np.ones((2, 3)), [[0, 1]], {"lam": -1.0}, "lam == -1.0, must be >= 0"),
    (np.ones((2, 3)), [[0, 1]], {"lam": np.nan}, "lam == nan, must be a finite number"),
    (np.ones((2, 3)), [[0, 1]], {"eta": 1.5}, "eta == 1.5, must be <= 1"),
    (np.ones((2, 3)), [[0, 1]], {"contact": [1, 2]}, "contact has 2 values but there are 1"),
    (np.ones((2, 3)), [[0, 1]], {"contact": [-1]}, "contact must be >= 0"),
])
def test_pairwise_rejects_bad_input(normals, edges, kwargs, match):
    with pytest.raises(ValueError, match=match):
        mrf.pairwise_weights(normals, edges, **kwargs)


def test_energy_by_hand(path_graph):
    unary, edges, weights = path_graph
    # data 0 + 0 + 0 + 0 + 0; cuts on all four edges of 0.7
    assert mrf.energy([0, 1, 0, 2, 0], unary, edges, weights) == pytest.approx(2.8)
    # data 0 + 1 + 0 + 1 + 0
    assert mrf.energy([0, 0, 0, 0, 0], unary, edges, weights) == pytest.approx(2.0)
    assert mrf.energy([0], [[1.5]], np.empty((0, 2)), []) == pytest.approx(1.5)


@pytest.mark.parametrize(("labels", "match"), [
    ([0, 1], "labels has 2 entries but the graph has 5 nodes"),
    ([0, 1, 0, 3, 0], r"labels must lie in \[0, 2\]"),
    ([0, 1, 0, -1, 0], r"labels must lie in \[0, 2\]"),
    ([[0, 1, 0, 1, 0]], r"labels must have shape \(n_nodes,\)"),
])
def test_energy_rejects_bad_labels(path_graph, labels, match):
    with pytest.raises(ValueError, match=match):
        mrf.energy(labels, *path_graph)
