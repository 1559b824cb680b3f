"""`hybrid rules mine / show / apply` on a tiny hand-written S3DIS-layout data set."""

import json
import subprocess
import sys

import numpy as np
import pytest

import hybrid.cli.rules as cli_rules
import rules
from hybrid.cli.main import main
from hybrid.data import DEFAULT_TAXONOMY, LabeledCloud
from hybrid.data.io import write_cloud

# room -> points per annotation class; hallway maps to no scene and must be skipped,
# the test split must not be mined
ROOMS = {
    "Area_1/office_1": {"wall": 40, "chair": 20, "table": 15, "board": 12},
    "Area_1/office_2": {"wall": 40, "chair": 25, "table": 15, "board": 12, "bookshelf": 12},
    "Area_1/office_3": {"wall": 40, "chair": 20, "table": 12, "board": 15},
    "Area_1/parlor_1": {"wall": 40, "chair": 20, "table": 15, "sofa": 30},
    "Area_1/parlor_2": {"wall": 40, "chair": 15, "table": 15, "sofa": 25},
    "Area_1/parlor_3": {"wall": 40, "chair": 15, "table": 20, "sofa": 25},
    "Area_2/bedroom_1": {"wall": 40, "bed": 40},
    "Area_2/bedroom_2": {"wall": 40, "bed": 35, "chair": 12},
    "Area_2/hallway_1": {"wall": 50},
    "Area_2/office_4": {"wall": 40, "sofa": 40},
}
TEST_ROOMS = ["Area_2/office_4"]
MINE = ["--presence-min-points", "10", "--min-support", "0.2", "--min-confidence", "0.5"]
SCENES = DEFAULT_TAXONOMY.scenes  # bedroom, conference, hospital, office, restaurant, parlor


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("s3dis")
    rng = np.random.default_rng(0)
    for room, classes in ROOMS.items():
        annotations = root / room / "Annotations"
        annotations.mkdir(parents=True)
        for name, n in classes.items():  # rows "x y z r g b"
            rows = np.column_stack([rng.random((n, 3)) * 4, rng.integers(0, 256, (n, 3))])
            np.savetxt(annotations / f"{name}_1.txt", rows, fmt="%.3f %.3f %.3f %d %d %d")
    (root / "splits.json").write_text(json.dumps(
        {"train": [r for r in ROOMS if r not in TEST_ROOMS], "test": TEST_ROOMS}))
    return root


@pytest.fixture(scope="module")
def rules_file(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("rules") / "rules.json"
    assert main(["rules", "mine", "--data", str(data_dir), "--out", str(out), *MINE]) == 0
    return out


def _office_cloud(path, classes=("wall", "chair", "table", "board")):
    labels = np.repeat([DEFAULT_TAXONOMY.class_index(c) for c in classes], 20)
    cloud = LabeledCloud(np.random.default_rng(1).random((len(labels), 3)), labels=labels)
    return write_cloud(path, cloud)


def _probs(**by_scene):
    return ",".join(str(by_scene.get(s, 0.0)) for s in SCENES)


def test_mine_writes_a_rules_file(rules_file, capsys):
    miner = rules.RuleMiner.from_file(rules_file)
    assert miner.n_samples_.tolist() == [2, 0, 0, 3, 0, 3]  # hallway and the test room out
    assert miner.get_params()["presence_min_points"] == 10
    as_text = {str(r) for r in miner.rules_}
    assert {"{board} → office", "{sofa} → parlor", "{bed} → bedroom"} <= as_text
    assert miner.relationship_.elements_of("office") == ("wall", "board", "chair", "table")


def test_mine_output_and_overwrite(data_dir, tmp_path, capsys):
    out = tmp_path / "r.json"
    sample = tmp_path / "sample.yaml"
    args = ["rules", "mine", "--data", str(data_dir), "--out", str(out),
            "--relationship-out", str(sample), *MINE]
    assert main(args) == 0
    assert "rules from 8 rooms (bedroom 2, office 3, parlor 3)" in capsys.readouterr().out
    assert "P(present | office) = 1.000" in sample.read_text()
    assert main(args) == 1
    assert "already exist(s); pass --overwrite" in capsys.readouterr().err
    assert main([*args, "--overwrite", "--no-prune-redundant"]) == 0
    assert rules.RuleMiner.from_file(out).prune_redundant is False


def test_mine_under_an_edited_sample(data_dir, tmp_path):
    sample = tmp_path / "edited.yaml"
    sample.write_text("format: scene-element-relationship\nversion: 1\nthreshold: null\n"
                      "scenes:\n  office: [board]\n  parlor: [sofa]\n")
    out = tmp_path / "r.json"
    assert main(["rules", "mine", "--data", str(data_dir), "--out", str(out),
                 "--relationship", str(sample), *MINE]) == 0
    assert {str(r) for r in rules.RuleMiner.from_file(out).rules_} == {
        "{board} → office", "{sofa} → parlor"}


def test_mine_all_rooms_and_bad_parameters(data_dir, tmp_path, capsys):
    out = tmp_path / "all.json"
    cache = tmp_path / "cache"
    assert main(["rules", "mine", "--data", str(data_dir), "--out", str(out), "--split",
                 "all", "--cache-dir", str(cache), "--algorithm", "apriori", *MINE]) == 0
    assert rules.RuleMiner.from_file(out).n_samples_[3] == 4  # office_4 too
    assert any(cache.rglob("*.npz"))
    assert main(["rules", "mine", "--data", str(data_dir), "--out", str(out), "--overwrite",
                 "--min-support", "0"]) == 1
    assert "min_support == 0.0, must be > 0" in capsys.readouterr().err


def test_mine_without_usable_rooms(tmp_path, capsys):
    (tmp_path / "Area_1" / "hallway_1" / "Annotations").mkdir(parents=True)
    np.savetxt(tmp_path / "Area_1/hallway_1/Annotations/wall_1.txt", np.ones((3, 6)))
    assert main(["rules", "mine", "--data", str(tmp_path), "--out",
                 str(tmp_path / "r.json"), "--split", "all"]) == 1
    assert "no room has both a known scene type and labels" in capsys.readouterr().err


def test_show(rules_file, capsys):
    assert main(["rules", "show", str(rules_file)]) == 0
    out = capsys.readouterr().out
    assert "antecedent" in out and "confidence" in out and "lift" in out
    row = next(line for line in out.splitlines() if line.startswith("board ") and "office" in line)
    assert row.split()[-3:] == ["0.375", "1.000", "2.67"]  # 3 of 8 rooms; 1 / (3/8)
    assert "relationship sample (P(present | scene) > 0.85):" in out
    assert "parlor" in out and "sofa 1.00" in out
    assert main(["rules", "show", str(rules_file), "--scene", "office", "--sort", "lift",
                 "--top", "2"]) == 0
    table = capsys.readouterr().out.split("\n\n")[1].splitlines()
    assert len(table) == 3 and all("-> office" in line for line in table[1:])


def test_show_errors(rules_file, tmp_path, capsys, monkeypatch):
    assert main(["rules", "show", str(rules_file), "--scene", "kitchen"]) == 1
    assert "unknown scene 'kitchen'" in capsys.readouterr().err
    assert main(["rules", "show", str(tmp_path / "none.json")]) == 1
    assert "does not exist" in capsys.readouterr().err
    monkeypatch.setattr(cli_rules, "DEFAULT_RULES", tmp_path / "rules_default.json")
    assert main(["rules", "show", "default"]) == 1
    assert "made by scripts/make_default_rules.sh" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "hybrid-scene-rules", "version": 99}))
    assert main(["rules", "show", str(bad)]) == 1
    assert "version 99 is not supported" in capsys.readouterr().err


def test_apply_flips_parlor_to_office(rules_file, tmp_path, capsys):
    cloud = _office_cloud(tmp_path / "office.ply")
    out_json = tmp_path / "correction.json"
    assert main(["rules", "apply", str(rules_file), "--cloud", str(cloud), "--scene-probs",
                 _probs(parlor=0.5, office=0.45, bedroom=0.05), "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    assert "elements present: board, chair, table, wall" in out
    assert "scene: office (model: parlor)" in out
    assert "parlor → office" in out and "board" in out
    report = json.loads(out_json.read_text())
    assert report["scene"] == "office" and report["changed"] is True


def test_apply_reads_a_json_report(rules_file, tmp_path, capsys):
    cloud = _office_cloud(tmp_path / "office.ply")
    report = tmp_path / "report.json"
    probs = dict(zip(SCENES, [0.05, 0.0, 0.0, 0.45, 0.0, 0.5], strict=True))
    for content in ({"scene": {"scene_probs": probs}}, {"scene_probs": list(probs.values())},
                    probs):
        report.write_text(json.dumps(content))
        assert main(["rules", "apply", str(rules_file), "--cloud", str(cloud),
                     "--scene-probs", str(report)]) == 0
        assert "scene: office (model: parlor)" in capsys.readouterr().out


def test_apply_keeps_a_clear_answer(rules_file, tmp_path, capsys):
    cloud = _office_cloud(tmp_path / "office.ply")
    assert main(["rules", "apply", str(rules_file), "--cloud", str(cloud), "--scene-probs",
                 _probs(parlor=0.8, office=0.2), "--delta", "0.1"]) == 0
    assert "parlor kept: margin 0.600 to office is not below δ=0.1" in capsys.readouterr().out


@pytest.mark.parametrize("probs, match", [
    ("0.5,x", "expected comma-separated numbers"),
    ("0.5,0.5", "must be 6 numbers"),
    ("REPORT", "no probability for scene"),
    ("LIST", "expected a list of 6 probabilities"),
    ("BROKEN", "is not valid JSON"),
])
def test_apply_bad_probabilities(rules_file, tmp_path, capsys, probs, match):
    cloud = _office_cloud(tmp_path / "office.ply")
    files = {"REPORT": '{"scene_probs": {"office": 1.0}}', "LIST": '"office"',
             "BROKEN": "{"}
    if probs in files:
        (tmp_path / "p.json").write_text(files[probs])
        probs = str(tmp_path / "p.json")
    assert main(["rules", "apply", str(rules_file), "--cloud", str(cloud),
                 "--scene-probs", probs]) == 1
    assert match in capsys.readouterr().err


def test_apply_needs_labels(rules_file, tmp_path, capsys):
    path = write_cloud(tmp_path / "plain.ply", LabeledCloud(np.zeros((4, 3))))
    assert main(["rules", "apply", str(rules_file), "--cloud", str(path), "--scene-probs",
                 _probs(office=1.0)]) == 1
    assert "has no per-point class labels" in capsys.readouterr().err


def test_cli_defaults_match_the_library():
    assert dict(cli_rules.MINER_DEFAULTS) == rules.RuleMiner().get_params()
    assert cli_rules.DEFAULT_DELTA == rules.DEFAULT_DELTA == 0.1


def test_subprocess_round_trip(rules_file):
    result = subprocess.run([sys.executable, "-m", "hybrid.cli.main", "rules", "show",
                             str(rules_file), "--scene", "bedroom"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert "bed" in result.stdout and "-> bedroom" in result.stdout
