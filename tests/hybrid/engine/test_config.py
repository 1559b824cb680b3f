import pytest

from hybrid.config import config_to_dict, load_config
from hybrid.engine.config import TrainConfig
from hybrid.engine.dataset import InputSpec
from hybrid.errors import InputError


def test_paper_defaults():
    cfg = TrainConfig()
    assert (cfg.n_points, cfg.batch_size, cfg.epochs) == (4096, 24, 50)
    assert (cfg.lr, cfg.weight_decay) == (1e-3, 1e-4)
    assert (cfg.k1, cfg.k2, cfg.loss) == (1.0, 1.0, "ce")
    assert (cfg.storage, cfg.save_every, cfg.loading) == ("single_task", 5, "scene")
    assert cfg.model_spec() == {"type": "dual_task_pointnet2"}
    assert cfg.input_spec() == InputSpec(features=("rgb", "room_xyz"))


def test_file_and_overrides(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("epochs: 7\nmodel: {type: pointnet2_seg_ssg, dropout: 0.2}\n"
                    "augment: {scale_low: 0.9}\n")
    cfg = load_config(TrainConfig, path, ["lr=0.01", "augment.rotate_z=false",
                                          "features=[rgb]", "seg_weights=[1, 2]"])
    assert cfg.epochs == 7 and cfg.lr == 0.01 and cfg.features == ["rgb"]
    assert cfg.model_spec() == {"type": "pointnet2_seg_ssg", "dropout": 0.2}
    assert cfg.augment.scale_low == 0.9 and cfg.augment.rotate_z is False
    assert cfg.seg_weights == [1, 2]
    again = load_config(TrainConfig, None, [])
    assert config_to_dict(again) == config_to_dict(TrainConfig())


def test_exponent_without_dot_is_a_float(tmp_path):
    # YAML 1.1 reads 5e-4 as a string; float options accept it from the CLI and from files
    cfg = load_config(TrainConfig, None, ["lr=5e-4", "lr_gamma=1"])
    assert cfg.lr == 5e-4 and isinstance(cfg.lr, float) and isinstance(cfg.lr_gamma, float)
    path = tmp_path / "c.yaml"
    path.write_text("weight_decay: 1e-5\n")
    assert load_config(TrainConfig, path).weight_decay == 1e-5
    # optional floats too (None stays None)
    from hybrid.pipeline import PipelineConfig

    seg = load_config(PipelineConfig, None, ["segmentation.voxel_size=5e-3"]).segmentation
    assert seg.voxel_size == 5e-3 and isinstance(seg.voxel_size, float)
    assert load_config(PipelineConfig).segmentation.voxel_size is None
    with pytest.raises(InputError, match="sparse_radius must be a number, got 'wide'"):
        load_config(PipelineConfig, None, ["segmentation.sparse_radius=wide"])


@pytest.mark.parametrize(("override", "match"), [
    ("loading=voxel", "loading must be one of scene, point, got 'voxel'"),
    ("loss=mse", "loss must be one of ce, nll, ce\\+nll"),
    ("n_points=0", "n_points == 0, must be >= 1"),
    ("epochs=2.5", "epochs must be an instance of int, not float"),
    ("save_every=-1", "save_every == -1, must be >= 0"),
    ("lr=0", "lr == 0.0, must be > 0.0"),
    ("lr=.nan", "lr == nan, must be a finite number"),
    ("k2=-0.5", "k2 == -0.5, must be >= 0.0"),
    ("seg_weights=inverse", "seg_weights must be one of none, balanced, balanced_cbrt, got "
                            "'inverse'"),
    ("scene_weights=3", "scene_weights must be one of none, balanced, balanced_cbrt or a list"),
    ("lr=fast", "lr must be a number, got 'fast'"),
    ("features=[xyz]", "features must be distinct names from rgb, room_xyz, normals, height"),
    ("sampling=blocks", "sampling must be one of room, two_scale, got 'blocks'"),
    ("frame=pca", "frame must be one of box, oriented, got 'pca'"),
    ("column_size=-1", "column_size must be > 0 metres, got -1.0"),
    ("columns_per_room=0", "columns_per_room == 0, must be >= 1"),
    ("column_balance=rare", "column_balance must be one of none, balanced, balanced_cbrt"),
    ("lr_schedule=linear", "lr_schedule must be one of step, cosine, got 'linear'"),
    ("lr_min=1", "lr_min must be <= lr, got lr_min=1.0, lr=0.001"),
    ("warmup_epochs=-1", "warmup_epochs == -1.0, must be >= 0.0"),
    ("augment.color_dropout=1.5", r"augment.color_dropout must lie in \[0, 1\], got 1.5"),
    ("model={tasks: [seg]}", "model must be a model type name or a mapping with a 'type' key"),
    ("augment.scale_high=0.5", "0 < low <= high"),
])
def test_invalid_values(override, match):
    with pytest.raises(InputError, match=match):
        load_config(TrainConfig, None, [override])
