"""The relationship sample: the strict 0.85 filter, the editable YAML file, validation."""

import numpy as np
import pytest

from rules import RelationshipSample, RuleFileError, occurrence_table, relationship_sample


def test_strict_threshold_on_a_hand_table():
    table = [[0.85, 0.86, 1.0],
             [np.nan, np.nan, np.nan],
             [0.5, 0.851, 0.849]]
    sample = relationship_sample(table, ["wall", "chair", "bed"], ["a", "b", "c"])
    assert sample.elements == {"a": ("chair", "bed"), "b": (), "c": ("chair",)}
    assert sample.threshold == 0.85


def test_exactly_17_of_20_is_excluded_18_of_20_included():
    # element 0 present in 17 of 20 rooms (occurrence 0.85), element 1 in 18 (0.9)
    counts = np.zeros((20, 2), dtype=int)
    counts[:17, 0] = 100
    counts[:18, 1] = 100
    table = occurrence_table(counts, np.zeros(20, dtype=int))
    assert table[0].tolist() == [0.85, 0.9]
    assert relationship_sample(table, ["door", "window"], ["office"]).elements == {
        "office": ("window",)}


def test_custom_threshold():
    sample = relationship_sample([[0.5, 0.7]], ["x", "y"], ["s"], threshold=0.6)
    assert sample.elements == {"s": ("y",)}


def test_yaml_round_trip_with_comments(tmp_path):
    sample = RelationshipSample({"office": ("chair", "board"), "parlor": ()}, 0.85)
    path = sample.save(tmp_path / "sample.yaml", {"office": {"chair": 0.97, "board": 0.9}})
    text = path.read_text()
    assert text.startswith("# Scene-element relationship sample")
    assert '- "chair"  # P(present | office) = 0.970' in text
    assert '"parlor": []' in text
    assert RelationshipSample.load(path) == sample
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left


def test_hand_written_file_loads(tmp_path):
    path = tmp_path / "edited.yaml"
    path.write_text("format: scene-element-relationship\nversion: 1\nthreshold: null\n"
                    "scenes:\n  office: [chair, board]\n  bedroom:\n    - bed\n  parlor:\n")
    sample = RelationshipSample.load(path)
    assert sample.elements == {"office": ("chair", "board"), "bedroom": ("bed",), "parlor": ()}
    assert sample.threshold is None
    assert sample.allows(frozenset({"board"}), "office")
    assert not sample.allows(frozenset({"board"}), "bedroom")
    assert sample.elements_of("hospital") == ()


@pytest.mark.parametrize("text, match", [
    ("scenes: [unclosed\n", "not a valid YAML file"),
    ("format: other\n", "not a relationship sample"),
    ("- a\n- b\n", "not a relationship sample"),
    ("format: scene-element-relationship\nversion: 7\n", "version 7 is not supported"),
    ("format: scene-element-relationship\nversion: 1\nscenes: [a]\n", "expected a mapping"),
    ("format: scene-element-relationship\nversion: 1\nscenes:\n  office: chair\n",
     "must be a list of names"),
    ("format: scene-element-relationship\nversion: 1\nscenes:\n  office: [chair, chair]\n",
     "chair appear more than once"),
    ("format: scene-element-relationship\nversion: 1\nscenes:\n  office: [3]\n",
     "non-empty strings"),
    ("format: scene-element-relationship\nversion: 1\nscenes:\n  7: [chair]\n",
     "scene names must be non-empty strings"),
    ("format: scene-element-relationship\nversion: 1\nthreshold: 2\nscenes: {}\n",
     "threshold == 2, must be <= 1"),
])
def test_malformed_files_rejected(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(RuleFileError, match=match):
        RelationshipSample.load(path)


def test_names_checked_against_the_taxonomy():
    sample = RelationshipSample({"office": ("chair", "desk")})
    with pytest.raises(ValueError, match="unknown element.*desk.*under 'office'"):
        sample.check_names(["chair"], ["office"])
    with pytest.raises(ValueError, match="unknown scene.*office"):
        sample.check_names(["chair", "desk"], ["parlor"])


def test_elements_must_be_a_mapping():
    with pytest.raises(ValueError, match="elements must map scene names"):
        RelationshipSample([("office", ["chair"])])


@pytest.mark.parametrize("table, match", [
    ([[0.5]], r"occurrence must have shape \(n_scenes, n_elements\) = \(1, 2\)"),
    ([[0.5, 1.2]], r"outside \[0, 1\]"),
])
def test_bad_occurrence_table(table, match):
    with pytest.raises(ValueError, match=match):
        relationship_sample(table, ["a", "b"], ["s"])


@pytest.mark.parametrize("names, match", [
    ("ab", "got the single string"),
    ([], "non-empty sequence"),
    (["a", "a"], "a appear more than once"),
    (["scene=a"], "may not start with 'scene='"),
])
def test_bad_vocabularies(names, match):
    with pytest.raises(ValueError, match=match):
        relationship_sample([[0.5]], names, ["s"])
