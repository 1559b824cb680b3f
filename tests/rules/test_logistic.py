"""The logistic scene scoring against hand-computed posteriors and scikit-learn's
multinomial logistic regression."""

from __future__ import annotations

import numpy as np
import pytest

from rules import SceneLogistic, log_shares
from rules.logistic import SHARE_FLOOR

ELEMENTS, SCENES = ["chair", "floor", "table"], ["office", "conference"]


def rooms(seed: int = 0, n: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offices with few chairs, conference rooms with many; the model's scene
    probabilities carry a weak hint of the truth."""
    rng = np.random.default_rng(seed)
    labels = np.arange(n) % 2
    chairs = np.where(labels == 1, rng.integers(200, 400, n), rng.integers(20, 120, n))
    counts = np.stack([chairs, rng.integers(500, 700, n), rng.integers(50, 150, n)], axis=1)
    hint = np.clip(0.5 + 0.1 * np.where(labels == 1, -1, 1) + rng.normal(0, 0.15, n), 0.05, 0.95)
    return np.stack([hint, 1 - hint], axis=1), counts, labels


def test_log_shares_by_hand():
    np.testing.assert_allclose(log_shares([[750, 250, 0], [0, 0, 0]]),
                               np.log([[0.75 + SHARE_FLOOR, 0.25 + SHARE_FLOOR, SHARE_FLOOR],
                                       [SHARE_FLOOR] * 3]))
    for bad in ([[-1, 2, 3]], [[np.nan, 1, 1]], np.zeros((2, 0)), np.zeros((1, 1, 1))):
        with pytest.raises(ValueError, match="element_counts"):
            log_shares(bad)


def test_posterior_from_stored_weights_by_hand():
    model = SceneLogistic.from_dict(
        {"prior_weight": 0.5, "intercept": [0.2, -0.2], "coef": [[1.0, 0, 0], [-1.0, 0, 2.0]],
         "feature_mean": [-2.0, -1.0, -3.0], "feature_scale": [2.0, 1.0, 1.0]},
        ELEMENTS, SCENES)
    counts = np.array([100, 800, 100])
    x = np.log(counts / 1000 + SHARE_FLOOR)
    z = (x - [-2.0, -1.0, -3.0]) / [2.0, 1.0, 1.0]
    logits = 0.5 * np.log([0.7, 0.3]) + [0.2, -0.2] + np.array([[1.0, 0, 0], [-1.0, 0, 2.0]]) @ z
    expected = np.exp(logits) / np.exp(logits).sum()
    np.testing.assert_allclose(model.predict_proba([[0.7, 0.3]], counts[None])[0], expected)
    correction = model.correct([0.7, 0.3], counts)
    np.testing.assert_allclose(correction.posterior, expected)
    assert correction.scoring == "logistic" and correction.model_scene == "office"
    assert correction.scene == SCENES[int(np.argmax(expected))]
    assert correction.changed == (correction.scene != "office")
    assert correction.margin == pytest.approx(0.4) and correction.fired == ()
    # the odds of the model's term and of the intercepts, for the chosen scene over the other
    chosen = SCENES.index(correction.scene)
    other = 1 - chosen
    prior = np.exp(0.5 * (np.log([0.7, 0.3])[chosen] - np.log([0.7, 0.3])[other]))
    bias = np.exp([0.2, -0.2][chosen] - [0.2, -0.2][other])
    assert f"model term ×{prior:.2f}, scene bias ×{bias:.2f})" in correction.explanation


def test_fit_matches_scikit_learn():
    sklearn = pytest.importorskip("sklearn.linear_model")
    probs, counts, labels = rooms()
    l2 = 0.05
    model = SceneLogistic(l2=l2).fit(probs, counts, labels, ELEMENTS, SCENES)
    shares = log_shares(counts)
    z = (shares - shares.mean(axis=0)) / shares.std(axis=0)
    # two scenes: scikit-learn fits the logit difference d = w1 - w0 under 0.5 ||d||^2 / (C n)
    # per room; ours splits it evenly (w1 = -w0 = d / 2), l2 / 4 ||d||^2: C = 2 / (l2 n).
    # The log-odds of the model enter scaled up, so that their weight is practically free
    big = 1e3
    log_odds = np.log(probs[:, 1]) - np.log(probs[:, 0])
    features = np.concatenate([big * log_odds[:, None], z], axis=1)
    reference = sklearn.LogisticRegression(C=2 / (l2 * len(labels)), tol=1e-10,
                                           max_iter=10_000).fit(features, labels)
    np.testing.assert_allclose(model.predict_proba(probs, counts),
                               reference.predict_proba(features), atol=2e-3)


def test_fit_is_the_minimum_of_its_objective():
    probs, counts, labels = rooms(seed=1)
    model = SceneLogistic(l2=0.1).fit(probs, counts, labels, ELEMENTS, SCENES)
    shares = log_shares(counts)
    z = (shares - model.feature_mean_) / model.feature_scale_

    def objective(prior_weight, intercept, coef):
        logits = prior_weight * np.log(probs) + intercept + z @ coef.T
        log_norm = np.log(np.exp(logits).sum(axis=1))
        loss = (log_norm - logits[np.arange(len(labels)), labels]).mean()
        return loss + 0.05 * (coef ** 2).sum() + 0.5e-4 * (prior_weight ** 2 + (intercept ** 2).sum())

    best = objective(model.prior_weight_, model.intercept_, model.coef_)
    rng = np.random.default_rng(0)
    for _ in range(50):  # no nearby point is lower
        step = 1e-2
        assert best <= objective(model.prior_weight_ + step * rng.normal(),
                                 model.intercept_ + step * rng.normal(size=2),
                                 model.coef_ + step * rng.normal(size=(2, 3))) + 1e-12


def test_learns_the_share_that_separates_the_scenes():
    probs, counts, labels = rooms(seed=2)
    model = SceneLogistic(l2=0.01).fit(probs, counts, labels, ELEMENTS, SCENES)
    assert (model.predict(probs, counts) == labels).mean() == 1.0
    chair = ELEMENTS.index("chair")
    assert model.coef_[1, chair] - model.coef_[0, chair] > 1.0  # chairs mean conference
    # the model says office, the room is full of chairs
    correction = model.correct([0.8, 0.2], [400, 500, 100])
    assert (correction.scene, correction.changed) == ("conference", True)
    assert correction.explanation.startswith("office → conference: ")
    # shares are compositional: more chairs is also less floor; both may be named
    assert "chair 40.0 % of the points" in correction.explanation
    kept = model.correct([0.8, 0.2], [30, 870, 100])
    assert not kept.changed and kept.explanation.startswith("office kept over conference")


def test_a_strong_penalty_leaves_the_model():
    probs, counts, labels = rooms(seed=3)
    model = SceneLogistic(l2=1e6).fit(probs, counts, labels, ELEMENTS, SCENES)
    assert np.abs(model.coef_).max() < 1e-4
    np.testing.assert_array_equal(model.predict(probs, counts), probs.argmax(axis=1))


def test_round_trip_and_refusals():
    probs, counts, labels = rooms(seed=4)
    model = SceneLogistic().fit(probs, counts, labels, ELEMENTS, SCENES)
    loaded = SceneLogistic.from_dict(model.to_dict(), ELEMENTS, SCENES)
    np.testing.assert_array_equal(loaded.predict_proba(probs, counts),
                                  model.predict_proba(probs, counts))
    data = model.to_dict()
    for key, value, message in (("coef", [[1.0, 2.0]], "coef must be finite numbers of shape"),
                                ("intercept", [np.nan, 0.0], "intercept must be finite"),
                                ("feature_scale", [1.0, 0.0, 1.0], "feature_scale must be positive"),
                                ("prior_weight", "x", "prior_weight must hold numbers")):
        with pytest.raises(ValueError, match=message):
            SceneLogistic.from_dict({**data, key: value}, ELEMENTS, SCENES)
    with pytest.raises(ValueError, match="the keys"):
        SceneLogistic.from_dict({"coef": data["coef"]}, ELEMENTS, SCENES)
    with pytest.raises(ValueError, match="element_counts must have shape"):
        model.predict(probs, counts[:, :2])
    with pytest.raises(ValueError, match="scene_probs must have shape"):
        model.predict(probs[:, :1], counts)
    with pytest.raises(ValueError, match="l2"):
        SceneLogistic(l2=0).fit(probs, counts, labels, ELEMENTS, SCENES)
    with pytest.raises(ValueError, match="scene_labels|scene label"):
        SceneLogistic().fit(probs, counts, labels + 5, ELEMENTS, SCENES)


def test_room_features_by_hand_and_object_counts():
    from rules import room_features

    features = room_features([[750, 250, 0]], [[2, 0, 5]])
    np.testing.assert_allclose(features[0, :3], np.log([0.751, 0.251, SHARE_FLOOR]))
    np.testing.assert_allclose(features[0, 3:], np.log1p([2, 0, 5]))
    with pytest.raises(ValueError, match="instance_counts must have the shape"):
        room_features([[750, 250, 0]], [[2, 0]])
    with pytest.raises(ValueError, match="non-negative object counts"):
        room_features([[750, 250, 0]], [[2, -1, 0]])


def test_object_counts_separate_rooms_of_equal_shares():
    # one long table or five small ones: the same share of table points
    rng = np.random.default_rng(5)
    labels = np.arange(40) % 2
    counts = np.stack([rng.integers(90, 110, 40), rng.integers(580, 620, 40),
                       rng.integers(190, 210, 40)], axis=1)
    tables = np.where(labels == 1, rng.integers(4, 7, 40), 1)
    instances = np.stack([rng.integers(6, 12, 40), np.ones(40, int), tables], axis=1)
    probs = np.full((40, 2), 0.5)
    shares_only = SceneLogistic(l2=0.01).fit(probs, counts, labels, ELEMENTS, SCENES)
    assert (shares_only.predict(probs, counts) == labels).mean() < 0.8
    model = SceneLogistic(l2=0.01).fit(probs, counts, labels, ELEMENTS, SCENES, instances)
    assert model.uses_instances_ and model.coef_.shape == (2, 6)
    assert (model.predict(probs, counts, instances) == labels).all()
    correction = model.correct([0.6, 0.4], [100, 600, 200], [8, 1, 5])
    assert correction.scene == "conference" and "5 table objects" in correction.explanation
    loaded = SceneLogistic.from_dict(model.to_dict(), ELEMENTS, SCENES)
    assert loaded.uses_instances_
    np.testing.assert_array_equal(loaded.predict_proba(probs, counts, instances),
                                  model.predict_proba(probs, counts, instances))
    with pytest.raises(ValueError, match="fitted with instance_counts: pass them too"):
        model.predict(probs, counts)
    with pytest.raises(ValueError, match="without instance_counts: leave them out"):
        shares_only.predict(probs, counts, instances)
