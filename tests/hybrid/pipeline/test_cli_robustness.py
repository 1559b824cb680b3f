"""`hybrid label` and friends under conditions users create: inputs of one name, a
folder labeled into itself, georeferenced coordinates, signals while writing, stale
staging folders of killed runs, a closed pipe, degenerate clouds."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from dataclasses import replace
from pathlib import Path

import laspy
import numpy as np
import pytest

from hybrid.cli.main import main
from hybrid.data import LabeledCloud
from hybrid.data.io import read_cloud, read_fields, write_cloud
from hybrid.report.outputs import remove_stale_staging, unique_stems

FAST = ["--set", "inference.votes=1", "--set", "inference.n_points=1024"]
FAR = np.array([1e7, 1e7, 0.0])
ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def small_room(room):
    return room.select(np.arange(0, len(room), 3))


def label(capsys, *args):
    code = main(["label", *map(str, args), *FAST])
    return code, capsys.readouterr()


def test_unique_stems():
    assert unique_stems(["a/base.ply", "b/base.ply", "c/base.pcd"]) == ["base", "base-2",
                                                                        "base-3"]
    # a numbered name never takes another input's own name
    assert unique_stems(["a/r.ply", "b/r.ply", "r-2.ply"]) == ["r", "r-3", "r-2"]
    assert unique_stems(["x.ply", "y.ply"]) == ["x", "y"]


def test_inputs_of_one_name_get_numbered_outputs(capsys, tmp_path, room, checkpoint, rules_file):
    for folder, n in (("a", 1500), ("b", 1000)):
        (tmp_path / folder).mkdir()
        write_cloud(tmp_path / folder / "base.ply", room.select(np.arange(n)))
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = out / f".base.staging-{dead.pid}-x1y2"
    stale.mkdir()
    (stale / "base.labeled.ply").write_text("half written")
    code, cap = label(capsys, tmp_path / "a" / "base.ply", tmp_path / "b" / "base.ply", "--out",
                      out, "--model", checkpoint, "--rules", rules_file, "--no-png")
    assert code == 0, cap.err
    assert "labeled 2 of 2" in cap.out and "are named base-2.*" in cap.out
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{s}.{k}" for s in ("base", "base-2") for k in ("labeled.ply", "report.json",
                                                         "config.yaml"))
    assert len(read_fields(out / "base.labeled.ply")["xyz"]) == 1500
    assert len(read_fields(out / "base-2.labeled.ply")["xyz"]) == 1000
    report = json.loads((out / "base-2.report.json").read_text())
    assert report["input"]["path"].endswith(os.path.join("b", "base.ply"))


def test_folder_labeled_into_itself_skips_its_outputs(capsys, tmp_path, small_room, checkpoint,
                                                       rules_file):
    write_cloud(tmp_path / "scan.ply", small_room)
    args = (tmp_path, "--out", tmp_path, "--model", checkpoint, "--rules", rules_file, "--no-png")
    for _ in range(2):
        code, cap = label(capsys, *args)
        assert code == 0, cap.err
        assert "labeled 1 of 1" in cap.out  # not scan.labeled.ply as a second input
    np.testing.assert_array_equal(read_cloud(tmp_path / "scan.ply").xyz, small_room.xyz)


def far_room(room, fmt, folder, shift):
    """``room`` with its minimum corner at 0.5 m, plus ``shift``, written as ``fmt``: the
    coordinates are exact in float64 either way, so both local frames are identical."""
    base = (room.xyz - room.xyz.min(axis=0)).astype(np.float32) + np.float32(0.5)
    folder.mkdir()
    path = folder / f"room.{fmt}"
    if fmt == "las":  # a survey file: 1/1024 m units, the shift as the LAS offset
        header = laspy.LasHeader(point_format=3, version="1.2")
        header.offsets, header.scales = shift, np.full(3, 2.0**-10)
        las = laspy.LasData(header)
        xyz = np.round(base.astype(np.float64) * 1024) / 1024 + shift
        las.x, las.y, las.z = xyz.T
        las.red, las.green, las.blue = (room.rgb.astype(np.uint16).T * 257)
        las.write(str(path))
        return path, xyz
    cloud = LabeledCloud(base.astype(np.float64) + shift, rgb=room.rgb, name="room")
    write_cloud(path, cloud)
    return path, cloud.world_xyz()


@pytest.mark.parametrize("fmt", ["ply", "npz", "las"])
def test_label_is_invariant_to_a_1e7_m_translation(capsys, tmp_path, small_room, checkpoint,
                                                   rules_file, fmt):
    outputs, out_format = {}, fmt
    for name, shift in (("near", np.zeros(3)), ("far", FAR)):
        path, xyz = far_room(small_room, fmt, tmp_path / name, shift)
        out = tmp_path / f"{name}_out"
        code, cap = label(capsys, path, "--out", out, "--model", checkpoint, "--rules",
                          rules_file, "--no-png", "--format", out_format)
        assert code == 0, cap.err
        fields = read_fields(out / f"room.labeled.{out_format}")
        np.testing.assert_array_equal(fields["xyz"], xyz)  # LAS: in the input's units
        outputs[name] = fields
        # the report says which local frame the points were processed in
        origin = np.array(json.loads((out / "room.report.json").read_text())["input"]["origin"])
        assert (origin == 0).all() if name == "near" else np.abs(origin - FAR).max() < 100
    near, far = outputs["near"], outputs["far"]
    np.testing.assert_array_equal(far["labels"], near["labels"])
    np.testing.assert_array_equal(far["segment"], near["segment"])
    np.testing.assert_array_equal(far["xyz"] - FAR, near["xyz"])


@pytest.mark.parametrize("fmt", ["ply", "las"])
def test_segment_is_invariant_to_a_1e7_m_translation(capsys, tmp_path, small_room, fmt):
    outputs = {}
    for name, shift in (("near", np.zeros(3)), ("far", FAR)):
        path, xyz = far_room(small_room, fmt, tmp_path / name, shift)
        out = tmp_path / f"{name}.ply"
        assert main(["segment", str(path), "--out", str(out)]) == 0
        text = capsys.readouterr().out
        outputs[name] = (read_fields(out), text.split(" points -> ")[1].split(",")[0])
        np.testing.assert_array_equal(outputs[name][0]["xyz"], xyz)
    (near, near_count), (far, far_count) = outputs["near"], outputs["far"]
    assert far_count == near_count
    np.testing.assert_array_equal(far["segment"], near["segment"])
    assert (near["segment"] >= 0).all()  # no point lost as "sparse"


def test_degenerate_cloud_is_warned(capsys, tmp_path, checkpoint, rules_file, caplog):
    path = write_cloud(tmp_path / "same.ply", LabeledCloud(np.ones((2000, 3)),
                                                            rgb=np.full((2000, 3), 90)))
    code, cap = label(capsys, path, "--out", tmp_path / "o", "--model", checkpoint, "--rules",
                      rules_file, "--no-png")
    assert code == 0
    assert "all 2000 points lie at one position (within 0.001 m)" in caplog.text
    line = LabeledCloud(np.column_stack([np.arange(50.0), np.zeros(50), np.zeros(50)]))
    assert "lie on one line" in line.degeneracy()
    assert replace(line, xyz=np.random.default_rng(0).random((50, 3))).degeneracy() is None


def test_missing_colours_are_one_warning_line(capsys, tmp_path, small_room, checkpoint,
                                              rules_file):
    path = write_cloud(tmp_path / "grey.ply", replace(small_room, rgb=None))
    args = (path, "--model", checkpoint, "--rules", rules_file, "--no-png")
    code, cap = label(capsys, *args, "--out", tmp_path / "o")
    assert code == 0, cap.err
    assert cap.err == ("hybrid label: warning: cloud 'grey' has no colours: the model sees "
                       "neutral grey and region growing runs on normals only\n")
    assert (tmp_path / "o" / "grey.labeled.ply").is_file()
    # --debug leaves warnings to Python (here pytest's recorder); main() restores the hook
    before = warnings.showwarning
    with pytest.warns(UserWarning, match="no colours"):
        code = main(["--debug", "label", *map(str, args), "--out", str(tmp_path / "d"), *FAST])
    assert code == 0
    assert "hybrid label: warning" not in capsys.readouterr().err
    assert warnings.showwarning is before


def test_remove_stale_staging(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".room.staging-{dead.pid}-abc"
    live = tmp_path / f".room.staging-{os.getpid()}-def"
    other = tmp_path / ".room.abc"  # not a staging folder
    for folder in (stale, live, other):
        folder.mkdir()
        (folder / "f").write_text("x")
    assert remove_stale_staging(tmp_path) == [stale]
    assert not stale.exists() and live.exists() and other.exists()


_SIGNAL_WHILE_WRITING = """
import os, signal, sys
from hybrid.report import views
real = views.write_png
def write_png(path, image):  # the signal arrives while outputs are being written
    real(path, image)
    os.kill(os.getpid(), signal.{signal})
views.write_png = write_png
from hybrid.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_sigterm_while_writing_leaves_nothing(tmp_path, room_file, checkpoint, rules_file):
    # SIGINT took this path already; SIGTERM (kill, timeouts, schedulers) now does too
    name, status, word = "SIGTERM", 143, "terminated"
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(_SIGNAL_WHILE_WRITING.format(signal=name)),
         "label", str(room_file), "--out", str(out), "--model", str(checkpoint), "--rules",
         str(rules_file), *FAST], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == status, done.stderr
    assert f"hybrid label: {word}" in done.stderr and "Traceback" not in done.stderr
    assert list(out.iterdir()) == []  # no output, no hidden staging folder


def test_closed_pipe_ends_quietly(rules_file):
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line (as `| head` after its lines)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        done = subprocess.run([sys.executable, "-m", "hybrid.cli.main", "rules", "show",
                               str(rules_file)], stdout=write, stderr=subprocess.PIPE,
                              env=env, timeout=120)
    finally:
        os.close(write)
    assert done.returncode == 141
    assert done.stderr == b""
