"""The versioned rules file: round trip, atomic writes, and rejection of bad files."""

import copy
import json
import os

import numpy as np
import pytest

import rules._io
from rules import RuleFile, RuleFileError, RuleMiner, load_rule_file

ELEMENTS = ("wall", "bed", "board", "sofa")
SCENES = ("bedroom", "office", "parlor")


@pytest.fixture(scope="module")
def miner():
    counts = np.array([[500, 300, 0, 0], [400, 200, 0, 30], [300, 0, 90, 0], [300, 0, 80, 0]])
    return RuleMiner(min_support=0.2, max_len=2).fit(counts, [0, 0, 1, 1], ELEMENTS, SCENES)


@pytest.fixture
def data(miner, tmp_path):
    return json.loads(miner.to_file(tmp_path / "rules.json").read_text())


def test_round_trip(miner, tmp_path):
    path = miner.to_file(tmp_path / "sub" / "rules.json")
    back = RuleMiner.from_file(path)
    assert back.get_params() == miner.get_params()
    assert back.rules_ == miner.rules_ and len(back.rules_) > 0
    assert back.relationship_ == miner.relationship_
    assert back.element_names_ == ELEMENTS and back.scene_names_ == SCENES
    np.testing.assert_array_equal(back.n_samples_, [2, 2, 0])
    np.testing.assert_array_equal(back.occurrence_, miner.occurrence_)  # NaN row for parlor
    assert np.isnan(back.occurrence_[2]).all()
    # and the file says what it is
    data = json.loads(path.read_text())
    assert (data["format"], data["version"]) == ("hybrid-scene-rules", 1)
    assert data["occurrence"]["parlor"] is None
    assert data["taxonomy"] == {"classes": list(ELEMENTS), "scenes": list(SCENES)}
    assert load_rule_file(path).rules == tuple(miner.rules_)


def test_written_atomically(miner, tmp_path, monkeypatch):
    path = miner.to_file(tmp_path / "rules.json")
    before = path.read_text()
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600

    def crash(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(rules._io.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        miner.to_file(path)
    assert path.read_text() == before
    assert os.listdir(tmp_path) == ["rules.json"]  # the temporary file is gone


def _mutations():
    def drop(key):
        return lambda d: d.pop(key)

    def set_(path, value):
        def apply(d):
            target = d
            for k in path[:-1]:
                target = target[k]
            target[path[-1]] = value
        return apply

    return [
        (set_(["version"], 2), "format version 2 is not supported; this build reads version"),
        (set_(["version"], "1"), "format version '1' is not supported"),
        (set_(["format"], "something-else"), "not a rules file"),
        (drop("rules"), r"missing key\(s\) \['rules'\]"),
        (set_(["comment"], "hi"), r"unknown key\(s\) \['comment'\]"),
        (set_(["parameters"], [1]), "'parameters' must be a mapping"),
        (set_(["taxonomy"], {"classes": ["wall"]}), "malformed taxonomy"),
        (set_(["taxonomy", "classes"], ["wall", "wall"]), "malformed taxonomy"),
        (set_(["n_samples", "office"], -1), "n_samples values must be integers >= 0"),
        (set_(["n_samples"], {"office": 2}), "'n_samples' must map every scene"),
        (set_(["occurrence", "office"], {"wall": 2.0}), "each occurrence entry must be null"),
        (set_(["rules"], {"a": 1}), "'rules' must be a list"),
        (set_(["rules", 0], "bed -> bedroom"), r"rules\[0\]: expected a mapping"),
        (set_(["rules", 0, "confidence"], 1.5), r"rules\[0\]: confidence == 1.5, must be <= 1"),
        (set_(["rules", 0, "antecedent"], []), r"rules\[0\]: antecedent must hold"),
        (set_(["rules", 0, "why"], "x"), r"rules\[0\]: missing key\(s\) \[\], unknown"),
        (lambda d: d["rules"][0].pop("lift"), r"rules\[0\]: missing key\(s\) \['lift'\]"),
        (set_(["rules", 0, "scene"], "kitchen"), "rules predict unknown scene.*kitchen"),
        (set_(["rules", 0, "antecedent"], ["desk"]), "rules use unknown element.*desk"),
        (set_(["relationship", "scenes", "office"], ["desk"]),
         "relationship sample lists unknown element.*desk"),
        (set_(["relationship"], [1]), "relationship: expected a mapping"),
    ]


@pytest.mark.parametrize("mutate, match", _mutations())
def test_malformed_files_rejected(data, tmp_path, mutate, match):
    bad = copy.deepcopy(data)
    mutate(bad)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(RuleFileError, match=match):
        RuleMiner.from_file(path)


@pytest.mark.parametrize("parameters, match", [
    ({"min_suport": 0.1}, "invalid mining parameters.*valid keys: algorithm"),
    ({"min_support": 5}, r"invalid mining parameters \(min_support == 5, must be <= 1"),
])
def test_bad_parameters_rejected(data, tmp_path, parameters, match):
    data["parameters"] = parameters
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(RuleFileError, match=match):
        RuleMiner.from_file(path)


def test_not_json(tmp_path):
    path = tmp_path / "rules.json"
    path.write_bytes(b"\xff\xfe not json")
    with pytest.raises(RuleFileError, match="not a JSON rules file"):
        RuleFile.load(path)
    path.write_text("[1, 2]")
    with pytest.raises(RuleFileError, match="not a rules file"):
        RuleFile.load(path)
    with pytest.raises(FileNotFoundError):
        RuleFile.load(tmp_path / "missing.json")
