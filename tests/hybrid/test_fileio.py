"""Path checks every command runs before any work (hybrid.fileio) and the config file
errors (hybrid.config): each names the path and the fix."""

from __future__ import annotations

import os

import numpy as np
import pytest

from hybrid.config import load_config
from hybrid.data.io import read_cloud
from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_dir, check_output_file
from hybrid.pipeline import PipelineConfig


def test_check_input_file(tmp_path):
    (tmp_path / "f.pt").write_bytes(b"")
    assert check_input_file(tmp_path / "f.pt", "checkpoint") == tmp_path / "f.pt"
    with pytest.raises(InputError, match=r"checkpoint .*nope\.pt does not exist"):
        check_input_file(tmp_path / "nope.pt", "checkpoint")
    with pytest.raises(InputError, match=r"checkpoint .* is a folder, not a file \(it holds "
                                         r"f\.pt\); pass the file itself \(e\.g\. x\)"):
        check_input_file(tmp_path, "checkpoint", " (e.g. x)")


def test_check_output_dir(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    assert check_output_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # checked, not created
    with pytest.raises(InputError, match=r"output folder .*file is a file; choose another"):
        check_output_dir(tmp_path / "file")
    with pytest.raises(InputError, match=r"lies under the file .*file; choose another --out"):
        check_output_dir(tmp_path / "file" / "sub")
    # as a user without write permission sees it (the tests may run as root)
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(InputError, match=r"is not writable \(.* denies writing\); choose"):
        check_output_dir(tmp_path / "new")


def test_check_output_file(tmp_path):
    source = tmp_path / "in.ply"
    source.write_text("x")
    with pytest.raises(InputError, match=r"--json .*in\.ply is the input file"):
        check_output_file(tmp_path / "." / "in.ply", [source], flag="--json")
    with pytest.raises(InputError, match=r"--out .* exists; pass --overwrite"):
        check_output_file(source, overwrite=False)
    assert check_output_file(source, overwrite=True) == source
    assert check_output_file(source) == source  # None: replacing is fine
    with pytest.raises(InputError, match=r"is a folder; give a file name"):
        check_output_file(tmp_path)
    with pytest.raises(InputError, match=r"cannot be written: .*in\.ply is a file"):
        check_output_file(source / "out.ply")


def test_reading_a_folder(tmp_path):
    (tmp_path / "scan.ply").mkdir()
    with pytest.raises(InputError, match=r"scan\.ply is a folder, not a point-cloud file"):
        read_cloud(tmp_path / "scan.ply")


@pytest.mark.parametrize(("text", "match"), [
    ("just words\n", r"config file .*c\.yaml must hold a YAML/JSON mapping of options .*got "
                     r"str 'just words'"),
    ("- 1\n- 2\n", r"must hold a YAML/JSON mapping .*got list"),
    ("mrf: {lamda: 1}\n", r"config file .*c\.yaml: unknown option 'lamda' in "
                          r"PipelineConfig\.mrf"),
    ("mrf: [unclosed\n", r"config file .*c\.yaml is not valid YAML/JSON"),
    ("mrf: 3\n", r"'mrf' is a section of options \(.*\), not a value \(got 3\)"),
])
def test_config_file_errors_name_the_file(tmp_path, text, match):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_config(PipelineConfig, path)


def test_config_file_not_text(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_bytes(np.random.default_rng(0).integers(128, 256, 64, dtype=np.uint8).tobytes())
    with pytest.raises(InputError, match=r"config file .*c\.yaml is not valid YAML/JSON"):
        load_config(PipelineConfig, path)


def test_override_of_a_section():
    with pytest.raises(InputError, match=r"'inference' is a section of options \(votes, "
                                         r".*\), not a value \(got 3\); set one of them, e\.g\. "
                                         r"inference\.votes=\.\.\."):
        load_config(PipelineConfig, None, ["inference=3"])
