"""A pipeline config checks every stage's parameters when it is built, with the checks
of the estimators that use them: `hybrid label` fails before loading a model."""

from __future__ import annotations

import pytest

from hybrid.cli.main import main
from hybrid.config import load_config
from hybrid.errors import InputError
from hybrid.pipeline import HybridLabeler, PipelineConfig


@pytest.mark.parametrize(("override", "message"), [
    ("segmentation.theta_deg=120", "segmentation.theta_deg == 120.0, must be <= 90.0"),
    ("segmentation.k=2", "segmentation.k == 2, must be >= 3"),
    ("segmentation.k=2.5", "segmentation.k must be an instance of int, not float"),
    ("segmentation.preset=pcl", "segmentation: unknown preset 'pcl'"),
    ("segmentation.sparse_radius=.inf", "segmentation.sparse_radius == inf, must be a finite"),
    ("mrf.lam=-1", r"mrf.lam == -1.0, must be >= 0"),
    ("mrf.eta=1.5", r"mrf.eta == 1.5, must be <= 1"),
    ("mrf.floor=0", r"mrf.floor == 0.0, must be > 0"),
    ("mrf.method=gibbs", r"mrf: unknown MRF method 'gibbs'; choose one of \['exact'"),
    ("mrf.max_cycles=0", "mrf.max_cycles == 0, must be >= 1"),
    ("voxel.voxel_size=0", "voxel.voxel_size == 0.0, must be > 0"),
    ("voxel.connectivity=8", r"voxel.connectivity must be one of \[6, 26\]"),
    ("inference.votes=0", "inference.votes == 0, must be >= 1"),
    ("inference.max_points=0", "inference.max_points == 0, must be >= 1"),
    ("inference.batch_size=true", "inference.batch_size must be an instance of int, not bool"),
    ("rules.delta=.nan", "rules.delta == nan, must be a finite number"),
    ("calibration.segment_class_bias=[0.5,.nan]",
     "calibration.segment_class_bias must be a list of finite"),
    ("calibration.point_class_bias=0.5", "calibration.point_class_bias must be a list of finite"),
])
def test_bad_stage_parameters_fail_when_the_config_is_built(override, message):
    with pytest.raises(InputError, match=message):
        load_config(PipelineConfig, None, [override])


def test_defaults_and_good_values_pass():
    config = load_config(PipelineConfig, None, ["segmentation.theta_deg=12", "mrf.lam=0",
                                                 "inference.max_points=null"])
    assert (config.segmentation.theta_deg, config.mrf.lam) == (12.0, 0.0)
    assert config.voxel_mrf_params() == {"voxel_size": 0.05, "connectivity": 6, "lam": 0.0,
                                         "floor": 1e-6, "method": "expansion",
                                         "max_cycles": 100}
    assert config.segment_mrf_params() == {"lam": 0.0, "eta": 0.8, "floor": 1e-6,
                                           "method": "expansion", "max_cycles": 100}


def test_label_fails_before_the_model_is_loaded(monkeypatch, capsys, tmp_path):
    def never(*args, **kwargs):
        raise AssertionError("the model was loaded")

    monkeypatch.setattr(HybridLabeler, "from_files", never)
    code = main(["label", str(tmp_path / "missing.ply"), "--out", str(tmp_path / "out"),
                 "--set", "segmentation.theta_deg=120"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "segmentation.theta_deg == 120.0, must be <= 90.0" in err
    assert not (tmp_path / "out").exists()
