"""The bad-input matrix: for every command, hostile or careless inputs end in exit status
1, exactly one line on stderr that names the file (or option) and what to do, no
traceback, nothing written to the output, and the inputs byte for byte unchanged."""

from __future__ import annotations

import io
import re
import struct
import zipfile

import numpy as np
import pytest
import torch

from hybrid.cli.main import main
from hybrid.data import LabeledCloud
from hybrid.data.io import write_cloud

FAST = ["--set", "inference.votes=1", "--set", "inference.n_points=1024"]


def npy_bytes(shape):
    stream = io.BytesIO()
    np.lib.format.write_array_header_1_0(stream, {"descr": "<f8", "fortran_order": False,
                                                  "shape": shape})
    return stream.getvalue() + bytes(48)


def huge_npz(path):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("xyz.npy", npy_bytes((10**11, 3)))


def huge_las(path):
    rng = np.random.default_rng(0)
    write_cloud(path, LabeledCloud(rng.random((50, 3)), rgb=rng.integers(0, 256, (50, 3))))
    data = bytearray(path.read_bytes())
    data[247:255] = struct.pack("<Q", 4 * 10**9)  # LAS 1.4 64-bit point count
    path.write_bytes(bytes(data))


#: One hostile file per format: (file name, builder, what the error line says).
BAD_FILES = {
    "ply-garbage": ("room.ply", lambda p: p.write_bytes(b"ply\nformat binary_little_endian 1.0\n"
                                                       b"element vertex 9\nproperty float x\n"
                                                       b"end_header\n\x00"),
                    r"corrupt or truncated \.ply file"),
    "ply-nan": ("room.ply", lambda p: p.write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        b"property float z\nend_header\n0 0 0\nnan 1 1\n"), r"NaN/inf coordinates; drop them"),
    "pcd-huge": ("room.pcd", lambda p: p.write_bytes(
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 100000000000\nDATA binary\n" + bytes(24)),
        r"declares 100000000000 points of 12 bytes .* corrupt or truncated"),
    "pcd-lzf": ("room.pcd", lambda p: p.write_bytes(
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n"
        + struct.pack("<II", 4, 12) + b"\xff\xff\xff\xff"), r"corrupt"),
    "txt-ragged": ("room.txt", lambda p: p.write_bytes(b"1 2 3 4 5 6\n1 2 3 4\n"),
                   r"line 2 has 4 values but line 1 has 6; every row needs the same columns"),
    "npy-huge": ("room.npy", lambda p: p.write_bytes(npy_bytes((10**11, 3))),
                 r"declares the array of shape \(100000000000, 3\)"),
    "npz-huge": ("room.npz", huge_npz, r"declares array 'xyz' of shape \(100000000000, 3\)"),
    "las-huge": ("room.las", huge_las, r"declares 4000000000 points"),
    "laz-huge": ("room.laz", huge_las, r"declares 4000000000 points"),
    "e57-garbage": ("room.e57", lambda p: p.write_bytes(b"ASTM-E57" + bytes(64)),
                    r"not a readable E57 file"),
}


def refused(capsys, argv, out, names, fix, inputs=()):
    """Run ``hybrid ARGV`` in-process and check everything a refusal must do."""
    before = {p: p.read_bytes() for p in inputs}
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert names in lines[0], lines[0]
    assert re.search(fix, lines[0]), lines[0]
    assert out is None or not out.exists() or not any(out.iterdir() if out.is_dir() else [out])
    for path, data in before.items():
        assert path.read_bytes() == data, f"{path} was modified"


@pytest.fixture
def good_cloud(tmp_path):
    rng = np.random.default_rng(0)
    return write_cloud(tmp_path / "good.ply", LabeledCloud(rng.random((300, 3)),
                                                           rgb=rng.integers(0, 256, (300, 3))))


# --- hybrid label ---------------------------------------------------------------------------


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_label_bad_files(capsys, tmp_path, checkpoint, rules_file, case):
    name, build, fix = BAD_FILES[case]
    path = tmp_path / name
    build(path)
    out = tmp_path / "out"
    refused(capsys, ["label", path, "--out", out, "--model", checkpoint, "--rules", rules_file,
                     *FAST], out, name, fix, [path])
    assert capsys.readouterr().err == ""


def test_label_names_a_bad_file_once(capsys, tmp_path, checkpoint, rules_file):
    path = tmp_path / "scan.txt"
    path.write_bytes(b"1 2 3\n1 2\n")
    assert main(["label", str(path), "--out", str(tmp_path / "o"), "--model", str(checkpoint),
                 "--rules", str(rules_file)]) == 1
    assert capsys.readouterr().err.count(str(path)) == 1


def label_options(tmp_path, good_cloud, checkpoint, rules_file):
    """(argv, names, fix) of each bad option of `hybrid label`."""
    folder = tmp_path / "models"
    folder.mkdir()
    (folder / "best.pt").write_bytes(b"")
    (tmp_path / "random.txt").write_text("just some words\n")
    (tmp_path / "afile").write_text("")
    labeled = tmp_path / "scans" / "x.labeled.ply"
    labeled.parent.mkdir()
    labeled.write_bytes(good_cloud.read_bytes())
    base = ["--model", checkpoint, "--rules", rules_file, *FAST]
    return {
        "missing": ([tmp_path / "nothing.ply", *base], "nothing.ply", r"no input matches"),
        "out-is-input": ([labeled, "--out", labeled.parent, *base], "x.labeled.ply",
                         r"would replace this input with its output; choose another --out"),
        "device-bogus": ([good_cloud, "--device", "bogus", *base], "'bogus'",
                         r"not a torch device; use cpu, cuda"),
        "set-section": ([good_cloud, "--set", "mrf=3", *base], "'mrf'",
                        r"is a section of options \(.*lam.*\), not a value .* e\.g\. mrf\.\w+="),
        "config-text": ([good_cloud, "--config", tmp_path / "random.txt", *base], "random.txt",
                        r"must hold a YAML/JSON mapping of options"),
        "config-missing": ([good_cloud, "--config", tmp_path / "no.yaml", *base], "no.yaml",
                           r"does not exist"),
        "model-folder": ([good_cloud, "--model", folder, "--rules", rules_file, *FAST], "models",
                         r"is a folder, not a file \(it holds best\.pt\); pass the file itself"),
        "rules-missing": ([good_cloud, "--model", checkpoint, "--rules", tmp_path / "r.json",
                           *FAST], "r.json", r"does not exist"),
        "out-under-file": ([good_cloud, "--out", tmp_path / "afile" / "sub", *base], "afile",
                           r"lies under the file .*; choose another --out"),
        "jobs": ([good_cloud, "--jobs", "0", *base], "--jobs", r"must be >= 1"),
        "scene-scoring-unfitted": ([good_cloud, "--scene-scoring", "likelihood",
                                    "--calibration", "none", *base], "likelihood",
                                   r"needs rules\.detection_rates: fit them with `hybrid "
                                   r"calibrate`"),
        "logistic-unfitted": ([good_cloud, "--scene-scoring", "logistic",
                               "--calibration", "none", *base], "logistic",
                              r"needs rules\.scene_logistic: fit it with `hybrid calibrate`"),
    }


LABEL_OPTIONS = ["missing", "out-is-input", "device-bogus", "set-section", "config-text",
                 "config-missing", "model-folder", "rules-missing", "out-under-file", "jobs",
                 "scene-scoring-unfitted", "logistic-unfitted"]


@pytest.mark.parametrize("case", LABEL_OPTIONS)
def test_label_bad_options(capsys, tmp_path, good_cloud, checkpoint, rules_file, case):
    argv, names, fix = label_options(tmp_path, good_cloud, checkpoint, rules_file)[case]
    if "--out" not in argv:
        argv = [*argv, "--out", tmp_path / "out"]
    out = tmp_path / "out" if case != "out-is-input" else None
    inputs = [good_cloud, tmp_path / "scans" / "x.labeled.ply", checkpoint, rules_file]
    refused(capsys, ["label", *argv], out, names, fix, inputs)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks a CPU-only build")
def test_label_cuda_on_a_cpu_build(capsys, tmp_path, good_cloud, checkpoint, rules_file):
    out = tmp_path / "out"
    refused(capsys, ["label", good_cloud, "--out", out, "--device", "cuda", "--model",
                     checkpoint, "--rules", rules_file], out, "'cuda'",
            r"CUDA is not available; use device=cpu", [good_cloud])


# --- hybrid segment -------------------------------------------------------------------------


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_segment_bad_files(capsys, tmp_path, case):
    name, build, fix = BAD_FILES[case]
    path = tmp_path / name
    build(path)
    out = tmp_path / "out" / "seg.ply"
    refused(capsys, ["segment", path, "--out", out, "--no-use-color"], out.parent, name, fix, [path])


@pytest.mark.parametrize(("case", "names", "fix"), [
    ("missing", "nothing.ply", r"input cloud .* does not exist"),
    ("folder", "scans", r"is a folder, not a file"),
    ("out-is-input", "good.ply", r"is the input file; inputs are never modified"),
    ("out-exists", "old.ply", r"exists; pass --overwrite to replace it"),
    ("out-under-file", "afile", r"cannot be written: .*afile is a file; choose another --out"),
])
def test_segment_bad_paths(capsys, tmp_path, good_cloud, case, names, fix):
    (tmp_path / "scans").mkdir()
    (tmp_path / "afile").write_text("")
    (tmp_path / "old.ply").write_text("keep")
    source, out, extra = {
        "missing": (tmp_path / "nothing.ply", tmp_path / "o" / "s.ply", []),
        "folder": (tmp_path / "scans", tmp_path / "o" / "s.ply", []),
        "out-is-input": (good_cloud, good_cloud, ["--overwrite"]),
        "out-exists": (good_cloud, tmp_path / "old.ply", []),
        "out-under-file": (good_cloud, tmp_path / "afile" / "s.ply", []),
    }[case]
    refused(capsys, ["segment", source, "--out", out, *extra], None, names, fix,
            [good_cloud, tmp_path / "old.ply"])
    assert not (tmp_path / "o").exists()


# --- hybrid mrf -----------------------------------------------------------------------------


def test_mrf_bad_graphs(capsys, tmp_path):
    graph = tmp_path / "g.npz"
    np.savez(graph, unary=np.zeros((2, 2)), edges=np.array([[0, 1]]), weights=np.ones(1))
    huge = tmp_path / "huge.npz"
    huge_npz(huge)
    with zipfile.ZipFile(huge, "a") as archive:
        archive.writestr("unary.npy", npy_bytes((10**11, 3)))
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not really")
    np.savez(tmp_path / "nounary.npz", edges=np.zeros((1, 2)))
    (tmp_path / "dir.npz").mkdir()
    np.savez(tmp_path / "obj.npz", unary=np.array([None], dtype=object))
    out = tmp_path / "labels.npz"
    cases = [
        ([huge], "huge.npz", r"declares array '\w+' of shape \(100000000000, 3\)"),
        ([tmp_path / "junk.npz"], "junk.npz", r"not a readable \.npz file"),
        ([tmp_path / "nounary.npz"], "nounary.npz", r"lacks array\(s\) \['unary'\]"),
        ([tmp_path / "missing.npz"], "missing.npz", r"graph .* does not exist"),
        ([tmp_path / "dir.npz"], "dir.npz", r"is a folder, not a file"),
        ([tmp_path / "obj.npz"], "obj.npz", r"holds Python objects, which are never loaded"),
        ([graph, "--out", graph], "g.npz", r"is the input file; inputs are never modified"),
        ([graph, "--out", tmp_path / "dir.npz"], "dir.npz", r"is a folder; give a file name"),
    ]
    for argv, names, fix in cases:
        refused(capsys, ["mrf", *argv, "--out", out] if "--out" not in argv else ["mrf", *argv],
                out, names, fix, [graph, huge])


def test_mrf_prints_huge_energies_compactly(capsys, tmp_path):
    graph = tmp_path / "g.npz"
    np.savez(graph, unary=np.array([[1e300, 2e300], [3e300, 1e300]]), edges=np.array([[0, 1]]),
             weights=np.ones(1))
    assert main(["mrf", str(graph)]) == 0
    text = capsys.readouterr().out
    assert "final energy 2.000000e+300" in text  # labels (0, 1): 1e300 + 1e300 + one cut
    assert all(len(value) < 16 for value in re.findall(r"energy (\S+)", text)), text
    np.savez(graph, unary=np.array([[1.0, 0.0], [0.0, 3.0]]), edges=np.array([[0, 1]]),
             weights=np.ones(1))
    assert main(["mrf", str(graph)]) == 0
    assert "final energy 1.000000 after" in capsys.readouterr().out  # small ones stay fixed


# --- hybrid rules apply / show ------------------------------------------------------------


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_rules_apply_bad_clouds(capsys, tmp_path, rules_file, case):
    name, build, fix = BAD_FILES[case]
    path = tmp_path / name
    build(path)
    out = tmp_path / "c.json"
    refused(capsys, ["rules", "apply", rules_file, "--cloud", path, "--scene-probs",
                     ",".join(["0.2"] * 5 + ["0"]), "--json", out], out, name, fix, [path])


def test_rules_apply_bad_paths(capsys, tmp_path, rules_file):
    labeled = write_cloud(tmp_path / "l.ply", LabeledCloud(np.random.default_rng(0).random(
        (20, 3)), labels=np.zeros(20, int)))
    probs = ",".join(["0.2"] * 5 + ["0"])
    (tmp_path / "d").mkdir()
    cases = [
        (["--cloud", tmp_path / "none.ply"], "none.ply", r"--cloud .* does not exist"),
        (["--cloud", tmp_path / "d"], "d", r"is a folder, not a file"),
        (["--cloud", labeled, "--json", labeled], "l.ply", r"--json .* is the input file"),
    ]
    for argv, names, fix in cases:
        refused(capsys, ["rules", "apply", rules_file, *argv, "--scene-probs", probs], None,
                names, fix, [labeled])
    refused(capsys, ["rules", "apply", tmp_path / "d", "--cloud", labeled, "--scene-probs",
                     probs], None, "d", r"rules file .* is a folder", [labeled])


def test_rules_show_negative_top(capsys, rules_file):
    refused(capsys, ["rules", "show", rules_file, "--top", "-3"], None, "--top",
            r"must be >= 0 \(rules to print\), got -3")
    assert main(["rules", "show", str(rules_file), "--top", "0"]) == 0
    assert "(no rule)" in capsys.readouterr().out


# --- hybrid synth ---------------------------------------------------------------------------


def test_synth_bad_outputs(capsys, tmp_path):
    existing = tmp_path / "office.ply"
    existing.write_text("keep")
    (tmp_path / "afile").write_text("")
    cases = [
        (["--out", existing], "office.ply", r"exists; pass --overwrite to replace it"),
        (["--out", tmp_path / "office.e57"], "office.e57",
         r"with --one, give a cloud file name ending in \.ply"),
        (["--out", tmp_path / "afile" / "o.ply"], "afile", r"afile is a file; choose another"),
    ]
    for argv, names, fix in cases:
        refused(capsys, ["synth", "--one", "office", "--points", "500", *argv], None, names, fix,
                [existing])
    assert not (tmp_path / "office.e57").exists()
    assert main(["synth", "--one", "office", "--points", "500", "--out", str(existing),
                 "--overwrite"]) == 0
    assert existing.read_bytes().startswith(b"ply")


# --- hybrid evaluate ------------------------------------------------------------------------


def test_evaluate_bad_inputs(capsys, tmp_path, checkpoint):
    (tmp_path / "runs").mkdir()
    (tmp_path / "data").mkdir()
    (tmp_path / "afile").write_text("")
    base = ["--data", tmp_path / "data"]
    cases = [
        (["--checkpoint", tmp_path / "none.pt", *base], "none.pt", r"does not exist"),
        (["--checkpoint", tmp_path / "runs", *base], "runs",
         r"is a folder, not a file; pass the file itself \(e\.g\. DIR/best\.pt\)"),
        (["--checkpoint", checkpoint, "--data", tmp_path / "nodata"], "nodata",
         r"is not a folder; give the data set root"),
        (["--checkpoint", checkpoint, *base, "--device", "bogus"], "'bogus'",
         r"not a torch device"),
        (["--checkpoint", checkpoint, *base, "--out", tmp_path / "afile" / "r.json"], "afile",
         r"cannot be written: .*afile is a file"),
        (["--checkpoint", checkpoint, *base, "--out", checkpoint], "model.pt",
         r"is the input file"),
    ]
    for argv, names, fix in cases:
        refused(capsys, ["evaluate", *argv], None, names, fix, [checkpoint])


# --- outputs refused before any work (folders that are files, outputs that are inputs) -----


def test_folder_outputs_under_a_file(capsys, tmp_path, checkpoint):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    (tmp_path / "data").mkdir()
    cases = [
        (["demo", "--points", "500", "--model", checkpoint, "--out", afile], "afile",
         r"output folder .*afile is a file; choose another --out"),
        (["demo", "--points", "500", "--model", checkpoint, "--out", afile / "sub"], "afile",
         r"lies under the file .*afile; choose another --out"),
        (["train", "--data", tmp_path / "data", "--out", afile], "afile",
         r"output folder .*afile is a file; choose another --out"),
        (["synth", "--rooms", "1", "--points", "500", "--out", afile], "afile",
         r"output folder .*afile is a file; choose another --out"),
        (["study", "scene", "--out", afile / "s"], "afile",
         r"lies under the file .*afile; choose another --out"),
    ]
    for argv, names, fix in cases:
        refused(capsys, argv, None, names, fix, [afile, checkpoint])


def test_study_bad_device_before_any_data(capsys, tmp_path):
    out = tmp_path / "studies"
    refused(capsys, ["study", "scene", "--out", out, "--set", "device=bogus"], out, "'bogus'",
            r"not a torch device")
    assert not out.exists()


def test_train_resume_without_a_run(capsys, tmp_path):
    out = tmp_path / "run"
    refused(capsys, ["train", "--out", out, "--resume"], out, "last.pt",
            r"cannot resume: .*last\.pt does not exist; train without --resume")


def test_ablate_bad_options(capsys, tmp_path, checkpoint, rules_file):
    (tmp_path / "data").mkdir()
    (tmp_path / "afile").write_text("")
    base = ["ablate", "--data", tmp_path / "data", "--model", checkpoint, "--rules", rules_file]
    cases = [
        (["--modes", ""], "--modes", r"names no mode; give one or more of point_argmax"),
        (["--modes", " , "], "--modes", r"names no mode"),
        (["--out", tmp_path / "afile" / "s.json"], "afile", r"cannot be written: .*afile is a "
                                                            r"file; choose another --out"),
        (["--out", rules_file], "rules.json", r"is the input file; inputs are never modified"),
        (["--cache-dir", tmp_path / "afile"], "afile",
         r"cache folder .*afile is a file; choose another --cache-dir"),
    ]
    for argv, names, fix in cases:
        refused(capsys, [*base, *argv], None, names, fix, [rules_file, checkpoint])


def test_calibrate_bad_outputs(capsys, tmp_path, checkpoint, rules_file):
    (tmp_path / "data").mkdir()
    (tmp_path / "afile").write_text("")
    base = ["calibrate", "--data", tmp_path / "data", "--model", checkpoint, "--rules",
            rules_file]
    cases = [
        (["--out", tmp_path / "afile" / "c.json"], "afile",
         r"cannot be written: .*afile is a file; choose another --out"),
        (["--out", tmp_path, "--overwrite"], str(tmp_path), r"is a folder; give a file name"),
        (["--out", rules_file, "--overwrite"], "rules.json",
         r"is the input file; inputs are never modified"),
    ]
    for argv, names, fix in cases:
        refused(capsys, [*base, *argv], None, names, fix, [rules_file, checkpoint])


def test_rules_mine_bad_paths(capsys, tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "afile").write_text("")
    sample = tmp_path / "sample.yaml"
    sample.write_text("format: scene-element-relationship\n")
    broken = tmp_path / "broken.yaml"
    broken.write_text("scenes: [bed\n")
    out = tmp_path / "rules.json"
    base = ["rules", "mine", "--data", tmp_path / "data"]
    cases = [
        (["--out", out, "--relationship", tmp_path / "none.yaml"], "none.yaml",
         r"--relationship sample .* does not exist"),
        (["--out", out, "--relationship", broken], "broken.yaml",
         r"not a valid YAML file \(.*\)$"),
        (["--out", sample, "--relationship", sample, "--overwrite"], "sample.yaml",
         r"is the input file; inputs are never modified"),
        (["--out", out, "--relationship", sample, "--relationship-out", sample, "--overwrite"],
         "sample.yaml", r"is the input file; inputs are never modified"),
        (["--out", out, "--relationship-out", out], "rules.json",
         r"--out and --relationship-out are both"),
        (["--out", out, "--relationship-out", tmp_path / "afile" / "s.yaml"], "afile",
         r"cannot be written: .*afile is a file; choose another --relationship-out"),
        (["--out", tmp_path / "afile" / "r.json"], "afile",
         r"cannot be written: .*afile is a file; choose another --out"),
    ]
    for argv, names, fix in cases:
        refused(capsys, [*base, *argv], None, names, fix, [sample])
        assert not out.exists()


def test_rules_apply_bad_probability_files(capsys, tmp_path, rules_file):
    labeled = write_cloud(tmp_path / "l.ply", LabeledCloud(np.random.default_rng(0).random(
        (20, 3)), labels=np.zeros(20, int)))
    (tmp_path / "d.json").mkdir()
    (tmp_path / "bin.json").write_bytes(bytes(range(256)))
    cases = [
        (tmp_path / "none.json", "none.json", r"--scene-probs file .* does not exist"),
        (tmp_path / "d.json", "d.json", r"--scene-probs file .* is a folder, not a file"),
        (tmp_path / "bin.json", "bin.json", r"is not a JSON file of scene probabilities"),
    ]
    for probs, names, fix in cases:
        refused(capsys, ["rules", "apply", rules_file, "--cloud", labeled, "--scene-probs",
                         probs], None, names, fix, [labeled])


def test_evaluate_bad_counts_before_the_rooms_load(capsys, tmp_path, checkpoint):
    (tmp_path / "data").mkdir()  # empty: the refusal must come before it is read
    base = ["evaluate", "--checkpoint", checkpoint, "--data", tmp_path / "data"]
    cases = [
        (["--seed", "-1"], "--seed", r"must be >= 0, got -1"),
        (["--votes", "0"], "--votes", r"must be >= 1, got 0"),
        (["--n-points", "-5"], "--n-points", r"must be >= 1, got -5"),
        (["--batch-size", "0"], "--batch-size", r"must be >= 1, got 0"),
        (["--max-points", "0"], "--max-points", r"must be >= 1, got 0"),
    ]
    for argv, names, fix in cases:
        refused(capsys, [*base, *argv], None, names, fix, [checkpoint])
