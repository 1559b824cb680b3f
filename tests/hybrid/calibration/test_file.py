"""Calibration files: round trip, refusals, and their place among the config layers."""

from __future__ import annotations

import json

import pytest

from hybrid.calibration import CALIBRATION_FORMAT, Calibration, resolve_calibration
from hybrid.calibration import file as calfile
from hybrid.errors import InputError
from hybrid.pipeline import PipelineConfig, load_pipeline_config

VALUES = {"calibration": {"class_temperature": 1.3, "scene_temperature": 2.5},
          "mrf": {"lam": 1.0, "eta": 0.7, "edge_weights": "contrast"},
          "voxel": {"lam": 0.1},
          "rules": {"delta": 0.3, "presence_min_points": 25, "presence_min_fraction": 0.01}}


@pytest.fixture
def cal_file(tmp_path):
    cal = Calibration(values=VALUES, validation={"before": {"x": 1}, "after": {"x": 2}},
                      fitted_on={"data": "d", "model_sha256": "0" * 64},
                      meta={"created": "now", "seconds": 3.0})
    return cal.save(tmp_path / "cal.json")


def test_round_trip(cal_file):
    data = json.loads(cal_file.read_text())
    assert data["format"] == CALIBRATION_FORMAT and data["values"] == VALUES
    loaded = Calibration.load(cal_file)
    assert loaded.values == VALUES and loaded.source == str(cal_file)
    assert loaded.validation["after"] == {"x": 2} and loaded.meta["seconds"] == 3.0
    assert loaded.to_dict() == data


def test_apply_sets_every_value(cal_file):
    config = Calibration.load(cal_file).apply(PipelineConfig(mode="voxel_mrf"))
    assert config.mode == "voxel_mrf"  # untouched values stay
    assert config.calibration.class_temperature == 1.3 and config.calibration.file == str(cal_file)
    assert (config.mrf.lam, config.mrf.eta, config.mrf.edge_weights) == (1.0, 0.7, "contrast")
    assert config.voxel.lam == 0.1
    assert (config.rules.delta, config.rules.presence_min_points) == (0.3, 25)


def test_layers_defaults_calibration_file_overrides(cal_file, tmp_path):
    user = tmp_path / "user.yaml"
    user.write_text("mrf:\n  lam: 2.0\n")
    config = load_pipeline_config(user, [f"calibration.file={cal_file}", "rules.delta=0.05"],
                                  model=tmp_path / "own.pt")
    assert config.calibration.file == str(cal_file)
    assert config.mrf.lam == 2.0          # the user's file beats the calibration
    assert config.rules.delta == 0.05     # --set beats both
    assert config.mrf.eta == 0.7          # the calibration beats the defaults
    assert config.calibration.scene_temperature == 2.5


def test_auto_applies_nothing_for_another_model(tmp_path):
    config = load_pipeline_config(model=tmp_path / "own.pt")
    assert config.calibration.file == "none" and config.mrf.lam == 0.5
    config = load_pipeline_config(overrides=["calibration.file=none"])
    assert config.calibration.file == "none" and config.calibration.class_temperature == 1.0


def test_auto_takes_the_bundled_file_for_the_bundled_model(cal_file, monkeypatch):
    monkeypatch.setattr(calfile, "BUNDLED_CALIBRATION", cal_file)
    assert resolve_calibration(None).source == str(cal_file)
    assert resolve_calibration("auto", calfile.DEMO_MODEL).source == str(cal_file)
    assert resolve_calibration("none") is None
    assert load_pipeline_config().calibration.file == str(cal_file)


def test_calibration_of_another_model_warns(cal_file, tmp_path):
    model = tmp_path / "own.pt"
    model.write_bytes(b"weights")
    with pytest.warns(UserWarning, match="fitted for another checkpoint"):
        assert resolve_calibration(str(cal_file), model) is not None


@pytest.mark.parametrize(("content", "match"), [
    (None, "does not exist"),
    ("{not json", "is not JSON"),
    (json.dumps({"format": "hybrid-calibration/0", "values": {}}), "has format 'hybrid-calibration/0'"),
    (json.dumps([1, 2]), "has format 'list'"),
    (json.dumps({"format": CALIBRATION_FORMAT}), "no 'values' mapping"),
    (json.dumps({"format": CALIBRATION_FORMAT, "values": {"mrf": {"lamda": 1}}}),
     "unknown option 'lamda'"),
    (json.dumps({"format": CALIBRATION_FORMAT,
                 "values": {"calibration": {"class_temperature": -1}}}),
     "class_temperature must be a number > 0"),
])
def test_bad_files_are_refused(tmp_path, content, match):
    path = tmp_path / "cal.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError, match=match):
        Calibration.load(path)


@pytest.mark.parametrize(("override", "match"), [
    ("calibration.scene_temperature=0", "scene_temperature must be a number > 0"),
    ("voxel.lam=-1", r"voxel.lam == -1.0, must be >= 0"),
    ("voxel.lam=true", "voxel.lam must be an instance of float, not bool"),
    ("voxel.lam=inf", "voxel.lam == inf, must be a finite number"),
    ("mrf.lam=-1", r"mrf.lam == -1.0, must be >= 0"),
    ("rules.presence_min_points=0", "presence_min_points must be an integer >= 1"),
    ("rules.presence_min_fraction=2", r"presence_min_fraction must lie in \[0, 1\]"),
    ("mrf.edge_weights=bogus", "edge_weights must be one of uniform, contact, contrast"),
    ("mrf.unary_scale=sum", "unary_scale must be one of mean, size"),
])
def test_bad_calibrated_values_are_refused(override, match):
    with pytest.raises(InputError, match=match):
        load_pipeline_config(overrides=[override, "calibration.file=none"])


def test_the_shipped_calibration_belongs_to_the_bundled_model():
    # a retrained demo model must ship with a refitted calibration (docs/pipeline.md)
    shipped = Calibration.load(calfile.BUNDLED_CALIBRATION)
    assert shipped.fitted_on["model_sha256"] == calfile.file_sha256(calfile.DEMO_MODEL)
    assert shipped.fitted_on["split"] == "val"
    assert {"before", "after"} <= set(shipped.validation)
    config = load_pipeline_config()
    assert config.calibration.file == str(calfile.BUNDLED_CALIBRATION)
    assert config.mrf.lam == shipped.values["mrf"]["lam"]
    assert config.calibration.class_temperature == shipped.values["calibration"][
        "class_temperature"]
