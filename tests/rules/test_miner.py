"""RuleMiner: equivalence with the functional pipeline, reviewed samples, errors."""

import numpy as np
import pytest

from estimator_base import NotFittedError
from rules import (
    RelationshipSample,
    RuleMiner,
    mine_rules,
    mine_scene_rules,
    occurrence_table,
    relationship_sample,
    scene_item,
)

ELEMENTS = ("wall", "bed", "chair", "table", "board", "sofa")
SCENES = ("bedroom", "office", "parlor", "hospital")
# P(element drawn) per scene type (hospital: no samples)
PROFILE = {"bedroom": [1.0, 0.95, 0.3, 0.2, 0.0, 0.1],
           "office": [1.0, 0.0, 1.0, 0.9, 0.9, 0.3],
           "parlor": [1.0, 0.0, 0.95, 0.95, 0.0, 0.95]}


def _rooms(seed=0, per_scene=31):
    rng = np.random.default_rng(seed)
    labels = np.repeat([0, 1, 2], per_scene)
    p = np.array([PROFILE[SCENES[s]] for s in labels])
    counts = (rng.random(p.shape) < p) * rng.integers(20, 2000, size=p.shape)
    return counts, labels


def test_fit_equals_the_functional_pipeline():
    counts, labels = _rooms()
    miner = RuleMiner(min_support=0.1, min_confidence=0.5, max_len=2).fit(
        counts, labels, ELEMENTS, SCENES)
    table = occurrence_table(counts, labels, n_scenes=4)
    np.testing.assert_array_equal(miner.occurrence_, table)
    assert miner.relationship_ == relationship_sample(table, ELEMENTS, SCENES)
    assert miner.n_samples_.tolist() == [31, 31, 31, 0]
    # transactions written out by hand, with the default presence rule (50 points or 0.5 %)
    transactions = []
    for row, s in zip(counts, labels, strict=True):
        present = {e for e, c in zip(ELEMENTS, row, strict=True)
                   if c > 0 and (c >= 50 or c >= 0.005 * row.sum())}
        transactions.append(present | {scene_item(SCENES[s])})
    assert miner.rules_ == mine_rules(transactions, min_support=0.1, min_confidence=0.5,
                                      max_len=2, relationship=miner.relationship_)
    assert mine_scene_rules(counts, labels, ELEMENTS, SCENES, min_support=0.1,
                            max_len=2) == miner.rules_


def test_fitted_rules_make_sense():
    counts, labels = _rooms()
    miner = RuleMiner(min_support=0.1, min_confidence=0.6).fit(counts, labels, ELEMENTS, SCENES)
    as_text = {str(r) for r in miner.rules_}
    assert "{bed} → bedroom" in as_text and "{board} → office" in as_text
    assert "{sofa} → parlor" in as_text
    assert all(r.antecedent <= set(miner.relationship_.elements_of(r.scene))
               for r in miner.rules_)
    assert miner.relationship_.elements_of("hospital") == ()
    # an office-like room that the model calls a parlor
    c = miner.correct([0.0, 0.46, 0.54, 0.0], miner.present_elements([500, 0, 800, 300, 90, 0]))
    assert c.scene == "office" and "board" in c.explanation


def test_apriori_gives_the_same_rules():
    counts, labels = _rooms(seed=3, per_scene=7)
    a = RuleMiner(min_support=0.1, algorithm="apriori").fit(counts, labels, ELEMENTS, SCENES)
    f = RuleMiner(min_support=0.1).fit(counts, labels, ELEMENTS, SCENES)
    assert a.rules_ == f.rules_


def test_reviewed_sample_replaces_the_threshold():
    counts, labels = _rooms()
    sample = RelationshipSample({"office": ("board",), "parlor": ("sofa", "chair")})
    miner = RuleMiner(min_support=0.1).fit(counts, labels, ELEMENTS, SCENES, relationship=sample)
    assert miner.relationship_ is sample
    assert {str(r) for r in miner.rules_} <= {"{board} → office", "{sofa} → parlor",
                                              "{chair} → parlor", "{chair, sofa} → parlor"}
    assert "{board} → office" in {str(r) for r in miner.rules_}


def test_present_elements_uses_the_fitted_thresholds():
    counts, labels = _rooms(per_scene=3)
    miner = RuleMiner(presence_min_points=100, presence_min_fraction=0.5).fit(
        counts, labels, ELEMENTS, SCENES)
    assert miner.present_elements([100, 99, 0, 0, 0, 0]) == {"wall"}
    assert miner.present_elements([0, 30, 10, 0, 0, 0]) == {"bed"}  # 30 >= 0.5 * 40


def test_get_params_round_trip():
    miner = RuleMiner(min_support=0.2, max_len=4)
    assert RuleMiner(**miner.get_params()).get_params() == miner.get_params()


@pytest.mark.parametrize("params, error, match", [
    ({"min_support": 0}, ValueError, "min_support == 0, must be > 0"),
    ({"min_confidence": 2}, ValueError, "min_confidence == 2, must be <= 1"),
    ({"min_lift": "1"}, TypeError, "min_lift must be an instance of float, not str"),
    ({"max_len": 0}, ValueError, "max_len == 0, must be >= 1"),
    ({"algorithm": "eclat"}, ValueError, "algorithm must be one of"),
    ({"presence_min_points": 0}, ValueError, "presence_min_points == 0, must be >= 1"),
    ({"presence_min_fraction": -0.1}, ValueError, "presence_min_fraction == -0.1, must be >= 0"),
    ({"occurrence_threshold": 1.1}, ValueError, "occurrence_threshold == 1.1, must be <= 1"),
])
def test_bad_parameters(params, error, match):
    counts, labels = _rooms(per_scene=2)
    with pytest.raises(error, match=match):
        RuleMiner(**params).fit(counts, labels, ELEMENTS, SCENES)


def test_bad_fit_inputs():
    counts, labels = _rooms(per_scene=2)
    with pytest.raises(ValueError, match="6 columns but there are 5 element names"):
        RuleMiner().fit(counts, labels, ELEMENTS[:5], SCENES)
    with pytest.raises(ValueError, match=r"scene_labels must lie in \[0, 1\]"):
        RuleMiner().fit(counts, labels, ELEMENTS, SCENES[:2])
    with pytest.raises(ValueError, match="relationship must be a RelationshipSample"):
        RuleMiner().fit(counts, labels, ELEMENTS, SCENES, relationship={"office": ["board"]})
    with pytest.raises(ValueError, match="unknown element.*desk"):
        RuleMiner().fit(counts, labels, ELEMENTS, SCENES,
                        relationship=RelationshipSample({"office": ("desk",)}))


def test_not_fitted_and_bad_present_counts():
    with pytest.raises(NotFittedError):
        RuleMiner().correct([1.0], set())
    with pytest.raises(NotFittedError):
        RuleMiner().to_file("never.json")
    counts, labels = _rooms(per_scene=2)
    miner = RuleMiner().fit(counts, labels, ELEMENTS, SCENES)
    with pytest.raises(ValueError, match=r"must have shape \(6,\) for one scene"):
        miner.present_elements(counts)
    with pytest.raises(ValueError, match="6 element names"):
        miner.present_elements([1, 2])
