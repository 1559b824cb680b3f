import json
import shutil
import subprocess
import sys

import pytest
import yaml

from hybrid.cli.main import main
from hybrid.data.loaders.s3dis import write_s3dis_room

TINY = ["--set", "model=tiny_dual_test", "--set", "n_points=64", "--set", "batch_size=4",
        "--set", "save_every=0"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    from _tiny import make_rooms

    root = tmp_path_factory.mktemp("data")
    rooms = make_rooms(3, n=150)
    ids = []
    for i, room in enumerate(rooms):
        ids.append(f"Area_1/{room.scene_name}_{i + 1}")
        write_s3dis_room(root / ids[-1], room)
    splits = {"train": ids[0:2] + ids[3:5], "val": [ids[2], ids[5]], "test": [ids[2], ids[5]]}
    (root / "splits.json").write_text(json.dumps(splits))
    return root


def test_train_resume_evaluate(tmp_path, data, capsys):
    run = tmp_path / "run"
    assert main(["--quiet", "train", "--data", str(data), "--out", str(run), *TINY,
                 "--set", "epochs=1"]) == 0
    assert "trained 1 epochs into" in capsys.readouterr().out
    assert main(["--quiet", "train", "--out", str(run), "--resume", "--set", "epochs=2"]) == 0
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["epochs"] == 2 and saved["data_root"] == str(data) and saved["n_points"] == 64
    history = json.loads((run / "metrics.json").read_text())["history"]
    assert [r["epoch"] for r in history] == [1, 2]
    capsys.readouterr()
    report = tmp_path / "eval.json"
    assert main(["--quiet", "evaluate", "--checkpoint", str(run / "last.pt"), "--data",
                 str(data), "--split", "test", "--votes", "1", "--matmul-precision", "medium",
                 "--out", str(report)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("test: 2 rooms, 300 points") and "segmentation  oAcc" in out
    assert "scene         oAcc" in out and f"report: {report}" in out
    saved = json.loads(report.read_text())
    assert saved["settings"]["n_points"] == 64 and saved["checkpoint_epoch"] == 2
    assert saved["settings"]["matmul_precision"] == "medium"


def test_two_scale_train_evaluate_and_spec_mismatch(tmp_path, data, capsys):
    run = tmp_path / "run"
    two = [item for value in ("sampling=two_scale", "columns_per_room=2",
                              "column_balance=balanced_cbrt", "features=[rgb,room_xyz,height]",
                              "frame=oriented", "augment.color_dropout=0.5",
                              "lr_schedule=cosine", "warmup_epochs=0.5",
                              f"cache_dir={tmp_path / 'cache'}") for item in ("--set", value)]
    assert main(["--quiet", "train", "--data", str(data), "--out", str(run), *TINY,
                 "--set", "epochs=1", *two]) == 0
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["sampling"] == "two_scale" and saved["augment"]["color_dropout"] == 0.5
    capsys.readouterr()
    assert main(["--quiet", "evaluate", "--checkpoint", str(run / "last.pt"), "--data",
                 str(data), "--split", "test", "--votes", "1"]) == 0
    assert "segmentation  oAcc" in capsys.readouterr().out
    # fine-tuning it on other inputs: one line naming the difference, no run written
    assert main(["--quiet", "train", "--data", str(data), "--out", str(tmp_path / "ft"),
                 *TINY, "--set", "epochs=1", *two[:-2], "--set", "normalize=center",
                 "--set", f"init_weights={run / 'last.pt'}"]) == 1
    err = capsys.readouterr().err
    assert "was trained on other inputs (normalize: checkpoint 'floor' vs data 'center')" in err
    assert err.count("\n") == 1 and not (tmp_path / "ft" / "last.pt").exists()


def test_train_from_config_file(tmp_path, data):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump({"model": {"type": "tiny_dual_test", "width": 8},
                                   "n_points": 32, "epochs": 1, "batch_size": 4}))
    assert main(["--quiet", "train", "--data", str(data), "--out", str(tmp_path / "r"),
                 "--config", str(cfg), "--set", "storage=full_task"]) == 0
    saved = yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())
    assert saved["model"]["width"] == 8 and saved["storage"] == "full_task"


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "--out", "{tmp}/r", *TINY], "no data: pass --data DIR"),
    (["train", "--data", "{data}", "--out", "{tmp}/r", "--set", "epoch=3"],
     "unknown option 'epoch'; valid: model, data_root"),
    (["train", "--data", "{data}", "--out", "{tmp}/r", "--set", "storage=best"],
     "storage must be one of single_task, full_task"),
    (["train", "--data", "{tmp}", "--out", "{tmp}/r", *TINY], "no rooms under"),
    (["train", "--data", "{data}", "--out", "{tmp}/r", "--resume", *TINY],
     "cannot resume: "),
    (["evaluate", "--checkpoint", "{tmp}/none.pt", "--data", "{data}"], "does not exist"),
])
def test_errors_are_one_line(tmp_path, data, capsys, argv, message):
    argv = [a.format(tmp=tmp_path, data=data) for a in argv]
    assert main(["--quiet", *argv]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_empty_split(data, tmp_path):
    from hybrid.engine.dataset import load_split
    from hybrid.errors import InputError

    root = tmp_path / "d"
    shutil.copytree(data, root)
    (root / "splits.json").write_text('{"train": ["Area_1/bedroom_1"], "val": []}')
    assert len(load_split(root, "train")) == 1
    with pytest.raises(InputError, match="split 'val' of .* has no rooms"):
        load_split(root, "val")


def test_existing_run_needs_resume_or_overwrite(tmp_path, data, capsys):
    argv = ["--quiet", "train", "--data", str(data), "--out", str(tmp_path), *TINY, "--set", "epochs=1"]
    assert main(argv) == 0
    assert main(argv) == 1
    assert "already holds a run" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0


def test_help(capsys):
    for command, flag in (("train", "--set KEY=VALUE"), ("evaluate", "--checkpoint CKPT")):
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
        assert exc.value.code == 0
        assert flag in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for option in ("sampling=two_scale", "column_size=2.0", "columns_per_room=4",
                   "column_balance=balanced_cbrt", "room_seg_loss=true",
                   "features=[rgb,room_xyz,normals,height]", "frame=oriented",
                   "augment.color_dropout=0.2", "augment.brightness=0.1",
                   "augment.contrast=0.2", "augment.white_balance=0.1", "lr_schedule=cosine",
                   "warmup_epochs=1"):
        assert option in text, option


def test_subprocess_entry_point(tmp_path):
    exe = shutil.which("hybrid") or sys.executable
    prefix = [exe] if exe.endswith("hybrid") else [exe, "-m", "hybrid.cli.main"]
    done = subprocess.run([*prefix, "train", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 1
    assert done.stderr.startswith("hybrid train: error: no data: pass --data DIR")
