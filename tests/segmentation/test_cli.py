import subprocess
import sys

import numpy as np
import pytest
from seg_scenes import make_room

from hybrid.cli.main import main
from hybrid.cli.segment import PRESET_VALUES
from hybrid.data.cloud import LabeledCloud
from hybrid.data.io import read_fields, write_cloud
from hybrid.report.colors import UNASSIGNED_COLOR, segment_colors
from segmentation import PRESETS


@pytest.fixture(scope="module")
def room_file(tmp_path_factory):
    xyz, rgb, labels = make_room(8000, seed=3)
    path = tmp_path_factory.mktemp("seg") / "room.ply"
    write_cloud(path, LabeledCloud(xyz, rgb=rgb, labels=labels, name="room"))
    return path


def test_segment_writes_ids_colours_and_reports(room_file, tmp_path, capsys):
    out = tmp_path / "segments.ply"
    before = room_file.read_bytes()
    assert main(["segment", str(room_file), "--out", str(out), "--theta", "8"]) == 0
    text = capsys.readouterr().out
    fields = read_fields(out)
    ids = fields["segment"]
    n_seg = len(np.unique(ids[ids >= 0]))
    assert f"8000 points -> {n_seg} segments" in text
    assert "ASA 1.0000" in text and "timings: thinning 0.00 s, neighbors" in text and "total" in text
    assert "labels" not in fields  # class-less output
    np.testing.assert_array_equal(fields["rgb"], segment_colors(ids))
    assert room_file.read_bytes() == before  # the input is untouched


def test_segment_through_a_voxel_grid(room_file, tmp_path, capsys):
    out = tmp_path / "thinned.ply"
    assert main(["segment", str(room_file), "--out", str(out), "--voxel-size", "0.15"]) == 0
    text = capsys.readouterr().out
    ids = read_fields(out)["segment"]
    assert "thinned on a 0.15 m grid" in text and (ids >= 0).all() and len(ids) == 8000
    asa = float(text.split("ASA ")[1].split()[0])
    assert asa > 0.95
    assert main(["segment", str(room_file), "--out", str(tmp_path / "x.ply"),
                 "--voxel-size", "-1"]) == 1
    assert "voxel_size must lie in [0.0, inf], got -1.0" in capsys.readouterr().err


def test_segment_refuses_to_overwrite_and_needs_colours(room_file, tmp_path, capsys):
    out = tmp_path / "s.ply"
    out.write_text("keep me")
    assert main(["segment", str(room_file), "--out", str(out)]) == 1
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert out.read_text() == "keep me"
    assert main(["segment", str(room_file), "--out", str(room_file), "--overwrite"]) == 1
    assert "is the input file" in capsys.readouterr().err
    bare = tmp_path / "bare.ply"
    write_cloud(bare, LabeledCloud(make_room(2000)[0]))
    assert main(["segment", str(bare), "--out", str(tmp_path / "b.ply")]) == 1
    assert "has no colours; pass --no-color" in capsys.readouterr().err
    assert main(["segment", str(bare), "--out", str(tmp_path / "b.ply"), "--file-normals",
                 "--no-color"]) == 1
    assert "has no normals; drop --file-normals" in capsys.readouterr().err
    assert main(["segment", str(bare), "--out", str(tmp_path / "b.ply"), "--no-color",
                 "--sparse-k", "0"]) == 0
    out_text = capsys.readouterr().out
    assert "filter off" in out_text and "ASA" not in out_text


def test_paper_preset_on_a_sparse_room_fails_with_advice(room_file, tmp_path, capsys):
    assert main(["segment", str(room_file), "--out", str(tmp_path / "p.ply"),
                 "--preset", "paper"]) == 1
    err = capsys.readouterr().err
    assert "survive the sparse filter" in err and "preset='auto'" in err
    assert not (tmp_path / "p.ply").exists()


def test_help_defaults_match_the_presets(capsys):
    assert PRESET_VALUES == {name: (PRESETS["auto"][name], PRESETS["paper"][name])
                             for name in PRESETS["auto"]}
    with pytest.raises(SystemExit):
        main(["segment", "--help"])
    assert "(auto: 15, paper: 30)" in " ".join(capsys.readouterr().out.split())


def test_segment_colours_are_fixed_per_id():
    ids = np.array([-1, 0, 1, 0, 7])
    rgb = segment_colors(ids)
    assert tuple(rgb[0]) == UNASSIGNED_COLOR
    np.testing.assert_array_equal(rgb[1], rgb[3])
    np.testing.assert_array_equal(segment_colors(np.array([7]))[0], rgb[4])
    assert (rgb[1:] >= 48).all() and len({tuple(c) for c in rgb[1:]}) == 3


def test_segment_via_subprocess(room_file, tmp_path):
    out = tmp_path / "sub.npz"
    run = subprocess.run([sys.executable, "-m", "hybrid.cli.main", "--verbose", "segment",
                          str(room_file),
                          "--out", str(out), "--min-size", "50"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "segments" in run.stdout and "growing:" in run.stderr  # progress log lines
    assert (read_fields(out)["segment"] >= 0).all()
