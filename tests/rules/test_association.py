"""Rule mining: hand-computed supports/confidences/lifts, a brute-force oracle, both
mlxtend algorithms, both association_rules signatures, and every error."""

import inspect
import itertools
import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mlxtend import frequent_patterns
from mlxtend.frequent_patterns import association_rules as real_association_rules

from rules import RelationshipSample, Rule, association_rules_kwargs, mine_rules, scene_item

# Eight hand-built transactions. Item counts: chair 6, table 5, board 3, bed 2, sofa 1;
# scenes: office 3, conference 2, bedroom 2, parlor 1.
TRANSACTIONS = [
    {"chair", "table", "scene=office"},
    {"chair", "table", "board", "scene=office"},
    {"chair", "board", "scene=office"},
    {"chair", "table", "scene=conference"},
    {"chair", "table", "board", "scene=conference"},
    {"bed", "scene=bedroom"},
    {"bed", "chair", "scene=bedroom"},
    {"sofa", "table", "scene=parlor"},
]


def _as_tuples(mined):
    return [(tuple(sorted(r.antecedent)), r.scene, r.support, r.confidence, r.lift)
            for r in mined]


def _hand_rules():
    # min_support 0.25 (>= 2 of 8 transactions), min_confidence 0.5, by hand:
    #   {bed}->bedroom: 2/8; conf 2/2; lift 1/(2/8) = 4
    #   {chair,table}->conference: 2/8; conf 2/4 (antecedent in t1,t2,t4,t5); lift .5/(2/8)
    #   {board}->office: 2/8; conf 2/3; lift (2/3)/(3/8) = 16/9
    #   {board,chair}->office: 2/8; conf 2/3 (antecedent t2,t3,t5); lift 16/9
    #   {chair}->office: 3/8; conf 3/6; lift .5/(3/8) = 4/3
    #   {chair,table}->office: 2/8; conf 2/4; lift 4/3
    # dropped: {table}->office conf 2/5, {chair}->conference 2/6, {table}->conference 2/5;
    # {sofa}, {bed,chair}, {board}->conference are below 2 transactions.
    return [
        (("bed",), "bedroom", 0.25, 1.0, 4.0),
        (("chair", "table"), "conference", 0.25, 0.5, 2.0),
        (("board",), "office", 0.25, 2 / 3, 16 / 9),
        (("board", "chair"), "office", 0.25, 2 / 3, 16 / 9),
        (("chair",), "office", 0.375, 0.5, 4 / 3),
        (("chair", "table"), "office", 0.25, 0.5, 4 / 3),
    ]


@pytest.mark.parametrize("algorithm", ["fpgrowth", "apriori"])
def test_hand_computed_rules(algorithm):
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, max_len=2,
                       algorithm=algorithm, prune_redundant=False)
    got, want = _as_tuples(mined), _hand_rules()
    assert [g[:2] for g in got] == [w[:2] for w in want]
    np.testing.assert_allclose([g[2:] for g in got], [w[2:] for w in want], rtol=1e-12)


def test_redundant_rules_pruned():
    # {board, chair} -> office has the confidence of {board} -> office (2/3), and
    # {chair, table} -> office that of {chair} -> office (1/2): both add nothing.
    # {chair, table} -> conference (1/2) beats {chair} (1/3) and {table} (2/5): kept.
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, max_len=2)
    assert [(tuple(sorted(r.antecedent)), r.scene) for r in mined] == [
        (("bed",), "bedroom"), (("chair", "table"), "conference"), (("board",), "office"),
        (("chair",), "office")]


def test_max_len_limits_the_antecedent():
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, max_len=1)
    assert [(tuple(sorted(r.antecedent)), r.scene) for r in mined] == [
        (("bed",), "bedroom"), (("board",), "office"), (("chair",), "office")]


def test_min_confidence_is_inclusive_and_filters():
    strict = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.6, max_len=2,
                        prune_redundant=False)
    assert {(tuple(sorted(r.antecedent)), r.scene) for r in strict} == {
        (("bed",), "bedroom"), (("board",), "office"), (("board", "chair"), "office")}


def test_relationship_sample_restricts_rules():
    sample = RelationshipSample({"office": ("chair", "table"), "bedroom": ("bed",)})
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, max_len=2,
                       relationship=sample, prune_redundant=False)
    assert [(tuple(sorted(r.antecedent)), r.scene) for r in mined] == [
        (("bed",), "bedroom"), (("chair",), "office"), (("chair", "table"), "office")]


def test_no_frequent_itemset_gives_no_rule(caplog):
    with caplog.at_level(logging.WARNING, logger="rules.association"):
        mined = mine_rules([{"a", "scene=x"}, {"b", "scene=y"}], min_support=0.9)
    assert mined == []
    assert "no itemset reaches min_support=0.9" in caplog.text


def test_min_lift_is_strict():
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, min_lift=4 / 3,
                       prune_redundant=False)
    assert [(tuple(sorted(r.antecedent)), r.scene) for r in mined] == [
        (("bed",), "bedroom"), (("chair", "table"), "conference"), (("board",), "office"),
        (("board", "chair"), "office")]
    # an antecedent independent of the scene (lift exactly 1) is dropped by default
    independent = [{"wall", "scene=a"}, {"wall", "scene=b"}]
    assert mine_rules(independent, min_support=0.5) == []
    assert len(mine_rules(independent, min_support=0.5, min_lift=0.9)) == 2


def test_duplicate_items_in_a_transaction_count_once():
    mined = mine_rules([["bed", "bed", "scene=bedroom"], ["bed", "scene=bedroom"]],
                       min_support=0.5, min_confidence=0.5, min_lift=0)
    assert _as_tuples(mined) == [(("bed",), "bedroom", 1.0, 1.0, 1.0)]


# --- brute force -------------------------------------------------------------------------

def _brute_force(transactions, min_support, min_confidence, min_lift, max_len, prune):
    n = len(transactions)
    elements = sorted({i for t in transactions for i in t if not i.startswith("scene=")})
    scenes = sorted({i for t in transactions for i in t if i.startswith("scene=")})
    out = {}
    for k in range(1, max_len + 1):
        for antecedent in itertools.combinations(elements, k):
            a = set(antecedent)
            n_a = sum(a <= t for t in transactions)
            for s in scenes:
                n_as = sum(a <= t and s in t for t in transactions)
                n_s = sum(s in t for t in transactions)
                lift = (n_as / n_a) / (n_s / n) if n_as else 0.0
                if n_as and n_as / n >= min_support and n_as / n_a >= min_confidence and (
                        round(lift, 12) > min_lift):
                    out[(antecedent, s[6:])] = (n_as / n, n_as / n_a, lift)
    if prune:  # drop A -> s when a sub-rule B -> s (B a proper subset of A) is as confident
        out = {(a, s): m for (a, s), m in out.items()
               if not any((b, s) in out and out[(b, s)][1] >= m[1] - 1e-12
                          for k in range(1, len(a)) for b in itertools.combinations(a, k))}
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 33),
       min_support=st.sampled_from([0.05, 0.1, 0.3]),
       min_confidence=st.sampled_from([0.0, 0.4, 0.8]),
       min_lift=st.sampled_from([0.0, 1.0, 1.3]), max_len=st.integers(1, 3),
       prune=st.booleans())
def test_matches_brute_force(seed, n, min_support, min_confidence, min_lift, max_len, prune):
    rng = np.random.default_rng(seed)
    names = ["a", "b", "c", "d", "e"]
    transactions = [{*(x for x, keep in zip(names, rng.random(5) < 0.5, strict=True) if keep),
                     scene_item(f"s{rng.integers(3)}")} for _ in range(n)]
    mined = mine_rules(transactions, min_support=min_support, min_confidence=min_confidence,
                       min_lift=min_lift, max_len=max_len, prune_redundant=prune)
    want = _brute_force(transactions, min_support, min_confidence, min_lift, max_len, prune)
    got = {(tuple(sorted(r.antecedent)), r.scene): (r.support, r.confidence, r.lift)
           for r in mined}
    assert got.keys() == want.keys()
    for key, metrics in want.items():
        np.testing.assert_allclose(got[key], metrics, rtol=1e-9)
    for r in mined:  # the invariants of any rule
        assert 0 <= r.support <= r.confidence <= 1
        assert r.lift >= 0


# --- the two association_rules signatures ----------------------------------------------

def test_kwargs_follow_the_signature():
    def old(df, metric="confidence", min_threshold=0.8, support_only=False):
        """mlxtend <= 0.23.1"""

    def new(df, num_itemsets, df_orig=None, null_values=False, metric="confidence"):
        """mlxtend 0.23.2 - 0.23.4"""

    assert association_rules_kwargs(old, 8) == {}
    assert association_rules_kwargs(new, 8) == {"num_itemsets": 8}
    installed = "num_itemsets" in inspect.signature(real_association_rules).parameters
    assert association_rules_kwargs(real_association_rules, 8) == (
        {"num_itemsets": 8} if installed else {})


def test_mining_with_old_signature(monkeypatch):
    calls = []

    def old_association_rules(df, metric="confidence", min_threshold=0.8, support_only=False):
        calls.append("old")
        return real_association_rules(df, metric=metric, min_threshold=min_threshold,
                                      support_only=support_only)

    monkeypatch.setattr(frequent_patterns, "association_rules", old_association_rules)
    mined = mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5, max_len=2,
                       prune_redundant=False)
    assert calls == ["old"]
    np.testing.assert_allclose([t[2:] for t in _as_tuples(mined)],
                               [t[2:] for t in _hand_rules()])


def test_mining_with_new_signature_passes_num_itemsets(monkeypatch):
    seen = {}

    def new_association_rules(df, num_itemsets, df_orig=None, null_values=False,
                              metric="confidence", min_threshold=0.8):
        seen["num_itemsets"] = num_itemsets
        return real_association_rules(df, metric=metric, min_threshold=min_threshold)

    monkeypatch.setattr(frequent_patterns, "association_rules", new_association_rules)
    mine_rules(TRANSACTIONS, min_support=0.25, min_confidence=0.5)
    assert seen == {"num_itemsets": len(TRANSACTIONS)}


# --- Rule and errors ---------------------------------------------------------------------

def test_rule_round_trip_and_str():
    rule = Rule(["table", "chair"], "office", 0.25, 0.5, 4 / 3)
    assert str(rule) == "{chair, table} → office"
    assert Rule.from_dict(rule.to_dict()) == rule
    assert rule.to_dict()["antecedent"] == ["chair", "table"]


@pytest.mark.parametrize("kwargs, error, match", [
    ({"antecedent": "chair"}, ValueError, "wrap it in a list"),
    ({"antecedent": []}, ValueError, "at least one element name"),
    ({"antecedent": [1]}, ValueError, "at least one element name"),
    ({"scene": ""}, ValueError, "scene must be a scene name"),
    ({"support": 1.5}, ValueError, "support == 1.5, must be <= 1"),
    ({"confidence": -0.1}, ValueError, "confidence == -0.1, must be >= 0"),
    ({"lift": float("inf")}, ValueError, "lift == inf, must be a finite number"),
    ({"lift": "2"}, TypeError, "lift must be an instance of float, not str"),
])
def test_rule_rejects_bad_fields(kwargs, error, match):
    fields = {"antecedent": ["chair"], "scene": "office", "support": 0.1,
              "confidence": 0.5, "lift": 1.0, **kwargs}
    with pytest.raises(error, match=match):
        Rule(**fields)


@pytest.mark.parametrize("transactions, match", [
    ([], "transactions is empty"),
    (["chair scene=office"], "transaction 0 is the string"),
    ([{"chair", 3, "scene=office"}], "non-string items"),
    ([{"chair"}], "exactly one scene item"),
    ([{"chair", "scene=a", "scene=b"}], "exactly one scene item"),
])
def test_bad_transactions(transactions, match):
    with pytest.raises(ValueError, match=match):
        mine_rules(transactions)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"min_support": 0}, ValueError, "min_support == 0, must be > 0"),
    ({"min_support": 2}, ValueError, "min_support == 2, must be <= 1"),
    ({"min_confidence": -1}, ValueError, "min_confidence == -1, must be >= 0"),
    ({"min_lift": -1}, ValueError, "min_lift == -1, must be >= 0"),
    ({"min_lift": float("nan")}, ValueError, "min_lift == nan, must be a finite number"),
    ({"max_len": 0}, ValueError, "max_len == 0, must be >= 1"),
    ({"max_len": 1.5}, TypeError, "max_len must be an instance of int, not float"),
    ({"algorithm": "eclat"}, ValueError, "algorithm must be one of 'fpgrowth', 'apriori'"),
    ({"prune_redundant": "yes"}, ValueError, "prune_redundant must be True or False"),
])
def test_bad_parameters(kwargs, error, match):
    with pytest.raises(error, match=match):
        mine_rules(TRANSACTIONS, **kwargs)
