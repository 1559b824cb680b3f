"""DetS3DMRF on segments: the normal gate, point labels, the estimator contract."""

from __future__ import annotations

import numpy as np
import pytest

import mrf


def _two_segments(normal_b):
    # segment 0 says class 0, segment 1 (weaker) says class 1
    probs = np.array([[0.9, 0.1]] * 3 + [[0.4, 0.6]] * 3)
    ids = np.array([0, 0, 0, 1, 1, 1])
    normals = np.array([[0.0, 0.0, 1.0], normal_b])
    return probs, ids, np.array([[0, 1]]), normals


@pytest.mark.parametrize(("normal_b", "smoothed"), [
    ([0.0, 0.0, 1.0], True),    # coplanar: penalty applies
    ([0.0, 0.0, -1.0], True),   # flipped normal, same plane: sign ignored
    ([1.0, 0.0, 0.0], False),   # sharp edge: the gate removes the penalty
    ([0.0, 0.8, 0.6], False),   # |cos| = 0.6 <= eta
])
def test_normal_gate_removes_penalty_across_sharp_edges(normal_b, smoothed):
    probs, ids, edges, normals = _two_segments(normal_b)
    model = mrf.SegmentMRF(lam=10.0).fit(probs, ids, edges, normals)
    assert model.labels_.tolist() == ([0, 0] if smoothed else [0, 1])
    assert model.weights_.tolist() == ([10.0] if smoothed else [0.0])
    assert model.point_labels_.tolist() == [0, 0, 0] + [0 if smoothed else 1] * 3


def test_estimator_attributes_and_functional_form():
    rng = np.random.default_rng(0)
    n_points, n_segments = 200, 12
    ids = rng.integers(-1, n_segments, n_points)
    probs = rng.dirichlet(np.ones(3), n_points)
    normals = rng.normal(size=(n_segments, 3))
    edges = np.stack([np.arange(11), np.arange(1, 12)], axis=1)
    contact = rng.integers(1, 9, 11)
    model = mrf.SegmentMRF(lam=0.7, eta=0.5, method="swap").fit(probs, ids, edges, normals,
                                                                 contact)
    np.testing.assert_allclose(model.unary_, mrf.unary_from_point_probs(probs, ids,
                                                                        n_segments=12))
    np.testing.assert_allclose(model.weights_, mrf.pairwise_weights(normals, edges, 0.7, 0.5,
                                                                    contact))
    assert model.result_.method == "swap" and model.labels_.shape == (12,)
    assert np.all(model.point_labels_[ids == -1] == -1)
    np.testing.assert_array_equal(model.point_labels_[ids >= 0], model.labels_[ids[ids >= 0]])
    labels, result = mrf.segment_mrf(probs, ids, edges, normals, contact, lam=0.7, eta=0.5,
                                     method="swap")
    np.testing.assert_array_equal(labels, model.point_labels_)
    assert result.energy == pytest.approx(model.result_.energy)
    np.testing.assert_array_equal(
        mrf.SegmentMRF(lam=0.7, eta=0.5, method="swap").fit_predict(probs, ids, edges, normals,
                                                                    contact), labels)


def test_segments_without_points_follow_their_neighbours():
    probs = np.array([[0.1, 0.9]] * 4)
    ids = np.array([0, 0, 2, 2])  # segment 1 has no points
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    model = mrf.SegmentMRF().fit(probs, ids, [[0, 1], [1, 2]], normals)
    assert model.labels_.tolist() == [1, 1, 1]


def test_segment_mrf_input_checks():
    probs, ids, edges, normals = _two_segments([0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"normals must have shape \(n_segments, 3\)"):
        mrf.SegmentMRF().fit(probs, ids, edges, normals[:, :2])
    with pytest.raises(ValueError, match="raise n_segments to at least 2"):
        mrf.SegmentMRF().fit(probs, ids, edges, normals[:1])
    with pytest.raises(ValueError, match="unknown MRF method"):
        mrf.SegmentMRF(method="gibbs").fit(probs, ids, edges, normals)
