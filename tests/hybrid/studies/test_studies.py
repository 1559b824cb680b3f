"""`hybrid study` and hybrid.studies: budgets, the catalog, cached cells, tables recomputed
from the saved predictions."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hybrid.cli.main import main
from hybrid.data.cloud import LabeledCloud
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.errors import InputError
from hybrid.studies import (
    BUDGETS,
    STUDIES,
    Budget,
    Cell,
    StudyRunner,
    get_budget,
    get_studies,
    row_scores,
    run_studies,
    to_markdown,
)
from hybrid.studies.runner import common_classes, keep_classes

#: One training step per cell: 3 rooms of 1000 points per scene (1 train, 1 val, 1 test room
#: each), one batch of the 6 training rooms; a sample holds a whole room, so inference runs
#: one forward pass per room (the model's cost per pass hardly depends on its size).
ONE_STEP = ["epochs=1", "n_points=1024", "batch_size=16", "rooms=3", "points=1000",
            "device=cpu"]


def _scores(truth, pred, k):
    # independent of hybrid.metrics: counts by hand
    keep = truth >= 0
    truth, pred = truth[keep], pred[keep]
    m = np.zeros((k, k), np.int64)
    np.add.at(m, (truth, pred), 1)
    tp, rows, cols = np.diag(m), m.sum(1), m.sum(0)
    in_truth, present = rows > 0, (rows + cols) > 0
    return {"oacc": 100 * tp.sum() / m.sum(),
            "macc": 100 * np.mean(tp[in_truth] / rows[in_truth]),
            "miou": 100 * np.mean(tp[present] / (rows + cols - tp)[present]),
            "acc": 100 * tp[in_truth] / rows[in_truth], "in_truth": in_truth}


@pytest.fixture(scope="module")
def studied(tmp_path_factory):
    out = tmp_path_factory.mktemp("studies")
    tables = run_studies(["rules", "labelings", "scene_only"], out,
                         budget=get_budget("small", ONE_STEP), progress=False)
    return out, tables


@pytest.mark.slow
def test_tables_equal_the_scores_recomputed_from_the_saved_predictions(studied):
    out, tables = studied
    assert set(tables) == {"rules", "labelings", "scene_only"}
    for name, table in tables.items():
        on_disk = json.loads((out / f"{name}.json").read_text())
        assert on_disk["rows"] == json.loads(json.dumps(table["rows"]))
        assert on_disk["budget"]["epochs"] == 1 and on_disk["commit"]
        k = len(on_disk["classes"])
        for row in on_disk["rows"]:
            with np.load(out / row["predictions"]) as data:
                truth = data[f"{table['task']}_true"].astype(np.int64)
                pred = data[row["key"]].astype(np.int64)
            expected = _scores(truth, pred, k)
            for metric in ("oacc", "miou"):
                if metric in table["metrics"]:
                    assert row["measured"][metric] == pytest.approx(expected[metric])
            if table["per_class"]:
                names = np.array(on_disk["classes"])[expected["in_truth"]]
                assert list(row["measured"]["acc"]) == list(names)
                np.testing.assert_allclose(list(row["measured"]["acc"].values()),
                                           expected["acc"])
                assert row["measured"]["macc"] == pytest.approx(expected["macc"])
            assert row["n"] == int((truth >= 0).sum())


@pytest.mark.slow
def test_the_markdown_puts_the_paper_beside_the_measured_figure(studied):
    out, tables = studied
    text = (out / "rules.md").read_text()
    measured = tables["rules"]["rows"][1]["measured"]["oacc"]
    assert f"| Model and association rule | {measured:.1f} (82.4) |" in text
    assert "[Dual-task] Tables 8-9" in text and "epochs 1" in text
    labelings = (out / "labelings.md").read_text()
    assert "(98.4)" in labelings and "DetS3DMRF" in labelings


@pytest.mark.slow
def test_rows_of_one_cell_share_its_predictions(studied):
    out, tables = studied
    cells = {row["cell"] for t in (tables["rules"], tables["labelings"]) for row in t["rows"]}
    assert len(cells) == 1  # one dual-task model serves both studies
    (cell,) = cells
    assert sorted(p.name for p in (out / "cells").iterdir()) == sorted(
        {cell, tables["scene_only"]["rows"][1]["cell"]})
    with np.load(out / "cells" / cell / "predictions_pipeline.npz") as data:
        assert data["seg_point_argmax"].shape == data["seg_true"].shape
        assert data["scene_rules"].shape == data["scene_true"].shape == (6,)
        assert data["scene_likelihood"].shape == (6,)
    assert (out / "cells" / cell / "rules.json").is_file()
    assert tables["scene_only"]["rows"][0]["cell"] == cell


@pytest.mark.slow
def test_a_second_run_reuses_the_cache(studied, monkeypatch):
    out, tables = studied
    import hybrid.engine.trainer
    import hybrid.infer

    def no(*args, **kwargs):
        raise AssertionError("the cache should have been used")

    monkeypatch.setattr(hybrid.engine.trainer, "train", no)
    monkeypatch.setattr(hybrid.infer, "predict", no)
    runner = StudyRunner(out, budget=get_budget("small", ONE_STEP), progress=False)
    again = runner.run(["labelings", "rules"])
    assert runner.trained_ == [] and runner.evaluated_ == []
    assert again["rules"]["rows"] == tables["rules"]["rows"]



@pytest.mark.slow
def test_the_cli_runs_a_study_and_lists_them(studied, capsys):
    out, _ = studied
    args = ["--quiet", "study", "scene_only", "--out", str(out)]
    for item in ONE_STEP:
        args += ["--set", item]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert f"scene_only: [Dual-task] Tables 11-12 -> {out / 'scene_only'}.md" in printed
    assert "| Scene recognition only | " in printed and "(70.6) |" in printed
    assert main(["study", "--list"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in STUDIES)


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["study", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "--budget {small,paper}" in text and "--set KEY=VALUE" in text and "--overwrite" in text


@pytest.mark.parametrize(("args", "message"), [
    (["study", "nope", "--out", "x"], "unknown study 'nope'; available: scene, scene_only"),
    (["study", "--out", "x"], "name at least one study"),
    (["study", "rules"], "--out is required"),
    (["study", "rules", "--out", "x", "--set", "rooms=2"], "rooms must be >= 3"),
    (["study", "rules", "--out", "x", "--set", "lr=1"], "unknown option 'lr'"),
])
def test_cli_errors_are_one_line(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()  # nothing written


def test_unknown_study_lists_the_available_ones():
    with pytest.raises(InputError, match="unknown study 'x'; available: scene, .*labelings"):
        get_studies(["x"])
    assert [s.name for s in get_studies(["rules", "scene", "rules"])] == ["rules", "scene"]
    assert len(get_studies(["all"])) == len(STUDIES)


def test_data_folder_must_be_a_data_set(tmp_path):
    with pytest.raises(InputError, match="is not a folder"):
        run_studies(["rules"], tmp_path / "out", data=tmp_path / "nope", progress=False)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no rooms under"):
        run_studies(["rules"], tmp_path / "out", data=tmp_path / "empty", progress=False)
    assert not (tmp_path / "out").exists()


def test_budgets():
    small = get_budget("small", ["epochs=3"])
    assert small.epochs == 3 and BUDGETS["small"].epochs == 24  # the preset is untouched
    paper = BUDGETS["paper"]
    assert (paper.n_points, paper.batch_size, paper.epochs) == (4096, 24, 50)
    assert small.train_overrides() == {"epochs": 3, "n_points": 2048, "batch_size": 8,
                                       "samples_per_room": 1, "seed": 0, "device": "auto"}
    with pytest.raises(InputError, match="unknown budget 'huge'; available: small, paper"):
        get_budget("huge")
    with pytest.raises(ValueError, match="budget epochs must be >= 1"):
        Budget(epochs=0)
    with pytest.raises(ValueError, match="budget data_seed must be >= 0"):
        Budget(data_seed=-1)


def test_catalog_rows_are_valid():
    from hybrid.pipeline import MODES

    for study in STUDIES.values():
        for row in study.rows:
            if row.evaluation == "pipeline":
                assert row.key in ({"scene_model", "scene_rules", "scene_likelihood"}
                                   | {f"seg_{m}" for m in MODES})
            else:
                assert row.key == f"{study.task}_model"
            assert row.key.startswith(study.task)
            paper = row.paper or {}
            assert set(paper) - {"acc"} <= set(study.metrics)
            if "acc" in paper:
                assert set(paper["acc"]) == set(DEFAULT_TAXONOMY.scenes)
    # the transcription of "Ours": its Acc is the mean of its single-scene accuracies
    ours = STUDIES["scene"].rows[0].paper
    assert np.mean(list(ours["acc"].values())) == pytest.approx(ours["macc"], abs=0.05)
    with pytest.raises(ValueError, match="elements must be one of all, common"):
        Cell("x", elements="some")


def _room(scene: int, classes: list[int], name: str) -> LabeledCloud:
    labels = np.repeat(classes, 60)
    xyz = np.random.default_rng(len(name)).random((len(labels), 3)).astype(np.float32)
    return LabeledCloud(xyz=xyz, labels=labels, scene=scene, name=name)


def test_common_classes_and_keep_classes():
    rooms = [_room(0, [0, 1, 2, 9], "a"), _room(0, [0, 1, 2], "b"), _room(3, [0, 2, 7], "c")]
    np.testing.assert_array_equal(common_classes(rooms), [0, 2])
    # class 1 is in every room of scene 0 but only half of scene 3's
    rooms.append(_room(3, [0, 1, 2], "d"))
    np.testing.assert_array_equal(common_classes(rooms), [0, 2])
    np.testing.assert_array_equal(common_classes(rooms, threshold=0.5), [0, 1, 2])
    kept = keep_classes(rooms[0], np.array([0, 2]))
    assert len(kept) == 120 and set(kept.labels.tolist()) == {0, 2}
    np.testing.assert_array_equal(kept.xyz, rooms[0].xyz[np.isin(rooms[0].labels, [0, 2])])
    with pytest.raises(InputError, match="no element class occurs in every scene type"):
        common_classes([_room(0, [1], "e"), _room(3, [2], "f")])


def test_row_scores_hand_computed():
    truth = np.array([0, 0, 1, 1, 2, -1])
    pred = np.array([0, 1, 1, 1, 0, 2])
    out = row_scores(truth, pred, ("a", "b", "c", "d"), ("oacc", "macc", "miou"), True)
    # confusion rows a: [1,1,0], b: [0,2,0], c: [1,0,0]; d absent from truth and prediction
    assert out["confusion"][:3] == [[1, 1, 0, 0], [0, 2, 0, 0], [1, 0, 0, 0]]
    assert out["oacc"] == pytest.approx(60.0)
    assert out["acc"] == pytest.approx({"a": 50.0, "b": 100.0, "c": 0.0})
    assert out["macc"] == pytest.approx(50.0)
    assert out["miou"] == pytest.approx(100 * (1 / 3 + 2 / 3 + 0) / 3)


def test_markdown_of_a_hand_made_table():
    table = {"title": "T", "source": "[Dual-task] Table 99", "task": "scene",
             "metrics": ["oacc"], "per_class": True, "classes": ["x", "y"], "note": "n.",
             "budget": {"epochs": 1}, "commit": "abc",
             "data": {"root": "/d", "content": "f00"},
             "rows": [{"label": "A", "measured": {"oacc": 12.345, "acc": {"x": 50.0}},
                       "paper": {"oacc": 76.5, "acc": {"x": 100}}, "n": 4},
                      {"label": "B", "measured": {"oacc": 1.0, "acc": {"x": 0.0}},
                       "paper": None, "n": 4}]}
    text = to_markdown(table)
    assert "| A | 12.3 (76.5) | 50.0 (100.0) |" in text
    assert "| B | 1.0 | 0.0 |" in text
    assert "|  | oAcc | x |" in text  # y is in no row's truth: no column
    assert "Budget: epochs 1. Data: /d (content f00). Code: abc." in text
    assert "Scored on 4 test rooms" in text and text.endswith("n.\n")

@pytest.mark.slow
def test_changed_inference_settings_reevaluate_without_training(studied, monkeypatch):
    out, _ = studied
    import hybrid.engine.trainer

    def no(*args, **kwargs):
        raise AssertionError("training is cached")

    monkeypatch.setattr(hybrid.engine.trainer, "train", no)
    runner = StudyRunner(out, budget=get_budget("small", [*ONE_STEP, "votes=2"]),
                         progress=False)
    runner.run(["scene_only"])
    assert runner.trained_ == [] and len(runner.evaluated_) == 2


@pytest.mark.slow
def test_an_interrupted_cell_resumes_from_last_pt(studied, monkeypatch):
    out, _ = studied
    import dataclasses

    import hybrid.engine.trainer

    real_train, calls = hybrid.engine.trainer.train, []

    def stops_after_one_epoch(config, folder, **kwargs):
        calls.append(kwargs["resume"])
        return real_train(dataclasses.replace(config, epochs=1), folder, **kwargs)

    budget = get_budget("small", [*ONE_STEP, "epochs=2"])
    monkeypatch.setattr(hybrid.engine.trainer, "train", stops_after_one_epoch)
    first = StudyRunner(out, budget=budget, progress=False)
    first.run(["labelings"])
    (folder,) = first.trained_
    monkeypatch.setattr(hybrid.engine.trainer, "train", lambda *a, **k: (
        calls.append(k["resume"]), real_train(*a, **k))[1])
    second = StudyRunner(out, budget=budget, progress=False)
    second.run(["labelings"])
    assert calls == [False, True] and second.trained_ == [folder]
    history = json.loads((out / "cells" / folder / "metrics.json").read_text())["history"]
    assert [row["epoch"] for row in history] == [1, 2]
    assert second.evaluated_ == [f"{folder}/pipeline"]  # new weights, new predictions


def test_code_version_falls_back_to_the_package_version(monkeypatch):
    import subprocess

    from hybrid import __version__
    from hybrid.studies.runner import code_version

    assert code_version()  # a git checkout here, or the version
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(
        a, 128, stdout="", stderr="fatal: not a git repository"))
    assert code_version() == __version__

    def missing(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(subprocess, "run", missing)
    assert code_version() == __version__
