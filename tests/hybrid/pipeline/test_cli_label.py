"""`hybrid label` and `hybrid demo` from the command line: outputs parse, bad inputs end
in one line with a non-zero exit and no partial outputs, batches go on past failures."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from hybrid.cli import demo as demo_cli
from hybrid.cli import label as label_cli
from hybrid.cli.main import main
from hybrid.data.formats import SUPPORTED_EXTENSIONS
from hybrid.data.io import read_fields
from hybrid.report import outputs


def run_label(capsys, *args):
    code = main(["label", *map(str, args), "--set", "inference.votes=1",
                 "--set", "inference.n_points=1024"])
    return code, capsys.readouterr()


def test_label_writes_every_output(capsys, tmp_path, room, room_file, checkpoint, rules_file):
    out = tmp_path / "out"
    code, cap = run_label(capsys, room_file, "--out", out, "--model", checkpoint,
                          "--rules", rules_file, "--html")
    assert code == 0, cap.err
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["office_3.labeled.ply", "office_3.report.json", "office_3.config.yaml",
                            "office_3.html", "office_3.top.class.png", "office_3.top.segment.png",
                            "office_3.perspective.class.png", "office_3.perspective.segment.png",
                            # the input has labels: truth | prediction | errors
                            "office_3.top.compare.png", "office_3.perspective.compare.png"])
    fields = read_fields(out / "office_3.labeled.ply")
    np.testing.assert_allclose(fields["xyz"], room.xyz)
    report = json.loads((out / "office_3.report.json").read_text())
    np.testing.assert_array_equal(np.bincount(fields["labels"], minlength=15),
                                  [c["points"] for c in report["classes"]])
    assert fields["segment"].max() + 1 == report["segments"]["count"]
    # the stages around the pipeline's: reading the input and writing the outputs
    assert report["timings"]["read"] > 0 and report["timings"]["write"] > 0
    # class colours follow the taxonomy
    from hybrid.data.taxonomy import DEFAULT_TAXONOMY
    np.testing.assert_array_equal(fields["rgb"], DEFAULT_TAXONOMY.color_table()[fields["labels"]])
    config = yaml.safe_load((out / "office_3.config.yaml").read_text())
    assert config["mrf"]["lam"] == 0.5 and config["inference"]["votes"] == 1
    assert f"office_3.ply: {len(room)} points" in cap.out


def test_parameters_reach_the_config(capsys, tmp_path, room_file, checkpoint, rules_file):
    out = tmp_path / "out"
    code, cap = run_label(capsys, room_file, "--out", out, "--model", checkpoint, "--rules",
                          rules_file, "--lam", "0.7", "--mode", "voxel_mrf", "--no-png",
                          "--format", "npz")
    assert code == 0, cap.err
    report = json.loads((out / "office_3.report.json").read_text())
    assert report["config"]["mode"] == "voxel_mrf" and report["config"]["mrf"]["lam"] == 0.7
    assert (out / "office_3.labeled.npz").is_file()
    assert not list(out.glob("*.png"))


def test_lam_flag_outranks_a_calibrated_voxel_lambda():
    """The shipped calibration fits a voxel.lam (2.0); --lam must still set the lambda the
    voxel MRF uses, not only the segment MRF's."""
    import argparse

    from hybrid.calibration.file import BUNDLED_CALIBRATION as CALIBRATION_PATH
    from hybrid.cli.pipeline_options import add_pipeline_options, pipeline_config

    calibrated = json.loads(CALIBRATION_PATH.read_text())["values"]["voxel"]["lam"]
    parser = argparse.ArgumentParser()
    add_pipeline_options(parser)
    plain = pipeline_config(parser.parse_args(["--calibration", str(CALIBRATION_PATH)]))
    assert plain.voxel.lam == calibrated != 0.7
    flagged = pipeline_config(parser.parse_args(["--calibration", str(CALIBRATION_PATH),
                                                 "--mode", "voxel_mrf", "--lam", "0.7"]))
    assert flagged.voxel.lam == 0.7 and flagged.mrf.lam == 0.7
    assert "--set mrf.lam=... --set voxel.lam=..." in " ".join(parser.format_help().split())


@pytest.mark.parametrize("content, expected", [
    (None, "does not exist|no input matches"),
    (b"ply\nformat ascii 1.0\nelement vertex 10\nproperty float x\nend_header\n1\n", "office_3"),
    (b"\x00\x01garbage", "office_3"),
])
def test_bad_input_is_one_line(capsys, tmp_path, checkpoint, rules_file, content, expected):
    bad = tmp_path / "office_3.ply"
    if content is not None:
        bad.write_bytes(content)
    out = tmp_path / "out"
    code, cap = run_label(capsys, bad, "--out", out, "--model", checkpoint, "--rules", rules_file)
    assert code == 1
    errors = [line for line in cap.err.splitlines() if "error" in line]
    assert len(errors) == 1 and "Traceback" not in cap.err
    assert not out.exists() or not any(out.iterdir())


def test_nan_cloud_is_refused_without_outputs(capsys, tmp_path, checkpoint, rules_file):
    path = tmp_path / "nan.npy"
    xyz = np.random.default_rng(0).random((100, 3))
    xyz[3, 1] = np.nan
    np.save(path, xyz)
    out = tmp_path / "out"
    code, cap = run_label(capsys, path, "--out", out, "--model", checkpoint, "--rules", rules_file)
    assert code == 1 and "NaN" in cap.err
    assert not out.exists() or not any(out.iterdir())


def test_batch_goes_on_past_a_bad_file(capsys, tmp_path, room_file, checkpoint, rules_file):
    (tmp_path / "broken.ply").write_bytes(b"not a ply")
    out = tmp_path / "out"
    code, cap = run_label(capsys, tmp_path, "--out", out, "--model", checkpoint,
                          "--rules", rules_file, "--no-png")
    assert code == 1
    assert "broken.ply" in cap.err
    assert (out / "office_3.report.json").is_file()
    assert not list(out.glob("broken*"))
    assert "labeled 1 of 2" in cap.out


def test_mismatched_checkpoint_is_one_line(capsys, tmp_path, room_file, rules_file):
    bogus = tmp_path / "model.pt"
    bogus.write_bytes(b"this is no checkpoint")
    code, cap = run_label(capsys, room_file, "--out", tmp_path / "o", "--model", bogus,
                          "--rules", rules_file)
    assert code == 1
    assert cap.err.count("\n") == 1 and "model.pt" in cap.err


def test_impossible_parameter(capsys, room_file, checkpoint, tmp_path):
    code, cap = run_label(capsys, room_file, "--out", tmp_path / "o", "--model", checkpoint,
                          "--set", "rules.delta=3")
    assert code == 1 and "rules.delta == 3.0, must be <= 1.0" in cap.err
    code, cap = run_label(capsys, room_file, "--out", tmp_path / "o", "--model", checkpoint,
                          "--set", "inference.matmul_precision=low")
    assert code == 1 and cap.err.count("\n") == 1
    assert "inference.matmul_precision must be one of highest, high, medium, got 'low'" in cap.err
    assert not (tmp_path / "o").exists()
    code, cap = run_label(capsys, room_file, "--model", checkpoint, "--set", "mrf.bogus=1")
    assert code == 1 and "unknown option 'bogus'" in cap.err


def test_jobs_label_files_in_parallel(capsys, tmp_path, room, checkpoint, rules_file):
    from dataclasses import replace

    from hybrid.data.io import write_cloud

    for i in range(2):
        write_cloud(tmp_path / f"room{i}.ply", replace(room, name=f"room{i}"))
    out = tmp_path / "out"
    code, cap = run_label(capsys, tmp_path / "room*.ply", "--out", out, "--model", checkpoint,
                          "--rules", rules_file, "--no-png", "--jobs", "2")
    assert code == 0, cap.err
    reports = [json.loads((out / f"room{i}.report.json").read_text()) for i in range(2)]
    assert reports[0]["classes"] == reports[1]["classes"]  # same cloud, same labels


class _Terminal(io.StringIO):
    def isatty(self) -> bool:  # tqdm draws its bars (disable=None) on terminals only
        return True


def test_a_file_bar_names_each_stage_as_it_starts(capsys, monkeypatch, tmp_path, room_file,
                                                   checkpoint, rules_file):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setenv("COLUMNS", "120")
    code, _ = run_label(capsys, room_file, "--out", tmp_path / "o", "--model", checkpoint,
                        "--rules", rules_file, "--no-png")
    assert code == 0
    shown = [f"office_3.ply: {stage} ({k}/5 stages done" for k, stage in
             enumerate(label_cli.FILE_STAGES)]
    drawn = terminal.getvalue()
    positions = [drawn.find(text) for text in shown]
    assert -1 not in positions, drawn
    assert positions == sorted(positions)  # in the order the stages run
    assert "labeling: 100%" in drawn  # the files bar around it


def test_demo_labels_a_room_and_prints_its_report(capsys, monkeypatch, tmp_path, checkpoint,
                                                  rules_file):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    out = tmp_path / "demo"
    code = main(["demo", "--points", "4000", "--out", str(out), "--model", str(checkpoint),
                 "--rules", str(rules_file), "--set", "inference.votes=1",
                 "--set", "inference.n_points=1024"])
    printed = capsys.readouterr().out
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"office_7.input.ply", "office_7.labeled.ply", "office_7.report.json",
            "office_7.html"} <= names
    report = json.loads((out / "office_7.report.json").read_text())
    assert "true scene: office" in printed
    assert f"model scene: {report['scene']['predicted']}" in printed
    truth = read_fields(out / "office_7.input.ply")["labels"]
    names = report["metrics"]["class_names"]
    present = [names[c] for c in np.unique(truth[truth >= 0])]
    assert len(present) >= 5  # wall, floor, ceiling, door, furniture...
    for name in present:  # one line per class of the room, with the report's IoU
        assert f"  {name:<10} IoU {report['metrics']['iou'][name]:.3f}" in printed
    assert printed.count(" IoU ") == len(present)
    assert f"mIoU {report['metrics']['miou']:.3f}" in printed
    # the input written beside the outputs is the room that was labeled
    assert len(read_fields(out / "office_7.input.ply")["xyz"]) == report["input"]["points"]
    drawn = terminal.getvalue()
    assert all(f"office 7: {stage}" in drawn for stage in demo_cli.DEMO_STAGES), drawn


def test_label_reports_its_stages_in_order(labeler, room):
    stages = []
    labels = labeler.label(room, on_stage=stages.append).labels
    assert stages == ["inference", "segmentation", "labeling"]
    np.testing.assert_array_equal(labels, labeler.label(room).labels)
    stages.clear()
    labeler.prepare(room, on_stage=stages.append)
    assert stages == ["inference", "segmentation"]


def test_every_label_format_is_a_cloud_format():
    assert outputs.CLOUD_FORMATS is label_cli.CLOUD_FORMATS
    assert {f".{name}" for name in outputs.CLOUD_FORMATS} <= set(SUPPORTED_EXTENSIONS)


def test_label_help_runs_as_a_program():
    done = subprocess.run([sys.executable, "-m", "hybrid.cli.main", "label", "--help"],
                          capture_output=True, text=True, check=True)
    assert "--jobs" in done.stdout and "--html" in done.stdout and "segment_mrf" in done.stdout


def test_label_help_and_the_pipeline_package_load_no_heavy_library(modules_loaded_by):
    # `hybrid label --help` answers at once, and `import hybrid.pipeline` (whose labeler
    # loads torch on first use) loads none of the numerical or plotting stacks
    code = ("from hybrid.cli.main import main\nimport hybrid.pipeline\n"
            "import hybrid.report.outputs\ntry:\n    main(['label', '--help'])\n"
            "except SystemExit:\n    pass\n")
    assert modules_loaded_by(code, ("torch", "numba", "scipy", "sklearn", "pandas", "mlxtend",
                                    "cv2", "open3d", "matplotlib", "laspy")) == []


def test_labeling_loads_neither_scikit_learn_nor_the_rule_miner(modules_loaded_by, tmp_path,
                                                               room_file, checkpoint, rules_file):
    # scikit-learn (with scipy.stats and pandas), mlxtend and scipy's optimisers cost over a
    # second of every `hybrid label`; labeling needs none of them
    code = ("from hybrid.cli.main import main\n"
            f"assert main(['--quiet', 'label', {str(room_file)!r}, '--out', "
            f"{str(tmp_path / 'out')!r}, '--model', {str(checkpoint)!r}, '--rules', "
            f"{str(rules_file)!r}, '--set', 'inference.votes=1', '--set', "
            "'inference.n_points=1024']) == 0\n")
    assert modules_loaded_by(code, ("sklearn", "pandas", "mlxtend", "scipy.stats",
                                    "scipy.optimize")) == []
    assert (tmp_path / "out" / "office_3.labeled.ply").is_file()


@pytest.mark.parametrize("concurrent", [True, False])
def test_first_input_regions_grow_while_the_model_loads(capsys, monkeypatch, tmp_path,
                                                        room_file, checkpoint, rules_file,
                                                        concurrent):
    from hybrid.pipeline import HybridLabeler, labeler

    events = []
    start_job, load = labeler.RegionGrowingJob.__init__, HybridLabeler.from_files.__func__

    def recording_job(self, *args):
        events.append("job")
        start_job(self, *args)

    def recording_load(cls, *args, **kwargs):
        events.append("model")
        return load(cls, *args, **kwargs)

    monkeypatch.setattr(labeler.RegionGrowingJob, "__init__", recording_job)
    monkeypatch.setattr(HybridLabeler, "from_files", classmethod(recording_load))
    code, cap = run_label(capsys, room_file, "--out", tmp_path / "out", "--model", checkpoint,
                          "--rules", rules_file, "--no-png", "--set",
                          f"concurrent_stages={str(concurrent).lower()}")
    assert code == 0, cap.err
    # one region growing, started before the model loads; none when the stages run in turn
    assert events == (["job", "model"] if concurrent else ["model"])
