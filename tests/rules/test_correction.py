"""Scene correction: the δ boundary, the exclusive-element decision, the fallbacks to
the model's answer, invariants, and every error."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rules import Rule, correct

# probabilities in the order bedroom, conference, office, parlor
PARLOR_OVER_OFFICE = [0.10, 0.05, 0.40, 0.45]


def test_exclusive_element_flips_parlor_to_office(hand_rules, scenes):
    c = correct(PARLOR_OVER_OFFICE, {"wall", "chair", "table", "board"}, hand_rules, 0.1,
                scene_names=scenes)
    assert (c.model_scene, c.scene, c.changed) == ("parlor", "office", True)
    assert c.candidates == ("parlor", "office")
    office = c.scores[1]
    assert office.exclusive == ("board",)
    assert c.scores[0].exclusive == ()  # chair and table occur in both scenes' rules
    assert "board" in c.explanation and c.explanation.startswith("parlor → office")
    assert {str(r) for r in c.fired} == {"{chair, table} → parlor", "{board} → office",
                                         "{chair, table} → office"}


def test_bookshelf_also_decides(hand_rules, scenes):
    c = correct(PARLOR_OVER_OFFICE, {"bookshelf"}, hand_rules, 0.1, scene_names=scenes)
    assert c.scene == "office" and "bookshelf" in c.explanation


def test_exclusive_element_of_the_top_keeps_it(hand_rules, scenes):
    c = correct(PARLOR_OVER_OFFICE, {"sofa", "chair", "table"}, hand_rules, 0.1,
                scene_names=scenes)
    assert (c.scene, c.changed) == ("parlor", False)
    assert c.explanation.startswith("parlor kept") and "sofa" in c.explanation


def test_equal_exclusives_then_confidence_decides(hand_rules, scenes):
    # board (office, conf 0.9) vs sofa (parlor, conf 0.7): one exclusive each
    c = correct(PARLOR_OVER_OFFICE, {"sofa", "board"}, hand_rules, 0.1, scene_names=scenes)
    assert c.scene == "office"
    assert [s.key for s in c.scores] == [(1, 0.7, 2.5), (1, 0.9, 3.0)]
    assert "best rule {board} → office (confidence 0.90" in c.explanation


def test_confidence_decides_without_exclusives(hand_rules, scenes):
    c = correct(PARLOR_OVER_OFFICE, {"chair", "table"}, hand_rules, 0.1, scene_names=scenes)
    assert c.scene == "office"  # {chair, table}: 0.60 for office vs 0.55 for parlor
    assert "beats parlor's best (confidence 0.55" in c.explanation


def test_no_rule_fires_keeps_the_model(hand_rules, scenes):
    c = correct(PARLOR_OVER_OFFICE, {"wall", "floor"}, hand_rules, 0.1, scene_names=scenes)
    assert (c.scene, c.changed, c.fired) == ("parlor", False, ())
    assert c.explanation.startswith("parlor kept: no rule fired")


def test_rules_that_do_not_separate_keep_the_model(scenes):
    tied = [Rule({"chair"}, "office", 0.2, 0.6, 1.5), Rule({"chair"}, "parlor", 0.1, 0.6, 1.5)]
    c = correct(PARLOR_OVER_OFFICE, {"chair"}, tied, 0.1, scene_names=scenes)
    assert (c.scene, c.changed) == ("parlor", False)
    assert "do not separate it from office" in c.explanation


def test_rules_of_a_distant_scene_are_ignored(hand_rules, scenes):
    # bed -> bedroom fires in principle, but bedroom (0.10) is not within δ of parlor
    c = correct(PARLOR_OVER_OFFICE, {"bed"}, hand_rules, 0.1, scene_names=scenes)
    assert c.scene == "parlor" and c.fired == ()


@pytest.mark.parametrize("gap, changed", [
    (0.1, False),          # exactly δ: not close (strict), the model stands
    (0.1 - 1e-6, True),    # just below δ: close, the rules decide
    (0.1 + 1e-6, False),   # just above δ
])
def test_delta_boundary(hand_rules, scenes, gap, changed):
    office = (1.0 - 0.1 - gap) / 2
    probs = [0.1, 0.0, office, office + gap]
    c = correct(probs, {"board"}, hand_rules, 0.1, scene_names=scenes)
    assert c.changed is changed
    assert c.margin == pytest.approx(gap)
    assert c.candidates == (("parlor", "office") if changed else ("parlor",))
    if not changed:
        assert c.explanation == f"parlor kept: margin {gap:.3f} to office is not below δ=0.1"


def test_decimal_inputs_exactly_delta_apart(hand_rules, scenes):
    # 0.5 - 0.4 is 0.09999999999999998 in floating point; still "exactly δ"
    c = correct([0.1, 0.0, 0.4, 0.5], {"board"}, hand_rules, 0.1, scene_names=scenes)
    assert not c.changed and c.candidates == ("parlor",)


def test_zero_delta_never_corrects(hand_rules, scenes):
    c = correct([0.0, 0.0, 0.5, 0.5], {"board"}, hand_rules, 0.0, scene_names=scenes)
    assert (c.scene, c.candidates) == ("office", ("office",))
    assert c.explanation == "office kept: the rules are off (δ=0)"


def test_three_candidates(hand_rules, scenes):
    c = correct([0.30, 0.25, 0.2, 0.25], {"bed"}, hand_rules, 0.2, scene_names=scenes)
    assert c.candidates == ("bedroom", "conference", "parlor", "office")
    assert c.scene == "bedroom" and c.scores[0].exclusive == ("bed",)


def test_boolean_mask_equals_names(hand_rules, scenes, elements):
    mask = np.isin(elements, ["chair", "table", "board"])
    by_mask = correct(PARLOR_OVER_OFFICE, mask, hand_rules, 0.1, scene_names=scenes,
                      element_names=elements)
    by_names = correct(PARLOR_OVER_OFFICE, ["chair", "table", "board"], hand_rules, 0.1,
                       scene_names=scenes, element_names=elements)
    assert by_mask == by_names


def test_single_scene():
    c = correct([1.0], set(), [], 0.5, scene_names=["office"])
    assert c.scene == "office" and c.margin == float("inf")
    assert c.to_dict()["margin"] is None


def test_to_dict_is_plain(hand_rules, scenes):
    d = correct(PARLOR_OVER_OFFICE, {"board"}, hand_rules, 0.1, scene_names=scenes).to_dict()
    assert d["scene"] == "office" and d["changed"] is True
    assert d["scores"][1]["exclusive"] == ["board"]
    assert d["fired"] == [{"antecedent": ["board"], "scene": "office", "support": 0.15,
                           "confidence": 0.9, "lift": 3.0}]


@settings(max_examples=60, deadline=None)
@given(raw=st.lists(st.floats(0, 1), min_size=4, max_size=4).filter(lambda v: sum(v) > 0),
       present=st.sets(st.sampled_from(["wall", "bed", "chair", "table", "board", "sofa"])),
       delta=st.floats(0, 1))
def test_invariants(hand_rules, scenes, raw, present, delta):
    probs = np.asarray(raw) / sum(raw)
    c = correct(probs, present, hand_rules, delta, scene_names=scenes)
    assert c.model_scene == scenes[int(np.argmax(probs))]
    assert c.scene in c.candidates and c.candidates[0] == c.model_scene
    assert c.changed == (c.scene != c.model_scene)
    assert all(r.antecedent <= present and r.scene in c.candidates for r in c.fired)
    without_rules = correct(probs, present, [], delta, scene_names=scenes)
    assert not without_rules.changed
    # rules of scenes that are not candidates change nothing
    extra = [Rule(present or {"wall"}, s, 0.5, 1.0, 9.0) for s in scenes
             if s not in c.candidates]
    assert correct(probs, present, [*hand_rules, *extra], delta, scene_names=scenes).scene == c.scene


@pytest.mark.parametrize("args, kwargs, match", [
    (([0.5, 0.5], set(), []), {}, r"must be 4 numbers, one per scene name, got shape \(2,\)"),
    ((["a", "b", "c", "d"], set(), []), {}, "must be 4 numbers"),
    (([0.5, 0.5, 0.5, -0.5], set(), []), {}, r"must lie in \[0, 1\]"),
    (([0.5, 0.5, 0.5, np.nan], set(), []), {}, r"must lie in \[0, 1\]"),
    (([0.5, 0.5, 0.5, 0.5], set(), []), {}, "must sum to 1.*got sum 2.0000"),
    (([0.25] * 4, "chair", []), {}, "got the single string"),
    (([0.25] * 4, {3}, []), {}, r"must hold element names \(str\)"),
    (([0.25] * 4, {"desk"}, []), {"element_names": ["chair"]}, "unknown element.*desk"),
    (([0.25] * 4, np.array([True]), []), {}, "needs element_names"),
    (([0.25] * 4, np.array([True]), []), {"element_names": ["a", "b"]},
     r"needs shape \(2,\)"),
    (([0.25] * 4, set(), ["{chair} -> office"]), {}, "must be rules.Rule objects"),
    (([0.25] * 4, set(), [Rule({"x"}, "kitchen", 0.1, 0.5, 1.0)]), {},
     "unknown scene.*kitchen"),
    (([0.25] * 4, set(), [Rule({"desk"}, "office", 0.1, 0.5, 1.0)]),
     {"element_names": ["chair"]}, "unknown element.*desk"),
    (([0.25] * 4, set(), [], 1.5), {}, "delta == 1.5, must be <= 1"),
])
def test_errors(scenes, args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        correct(*args, scene_names=scenes, **kwargs)
