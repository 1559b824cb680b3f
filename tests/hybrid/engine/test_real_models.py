"""The engine with the real model zoo (small sizes): training, checkpoint, inference."""

import dataclasses

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from hybrid.engine.checkpoint import load_model
from hybrid.engine.config import TrainConfig
from hybrid.engine.dataset import RoomSamples
from hybrid.engine.losses import DualTaskLoss
from hybrid.engine.trainer import model_config_for, train
from hybrid.infer import predict
from hybrid.models.registry import build_model

BASELINES = ("pointnet_cls", "pointnet_seg", "pointnet2_cls_msg", "pointnet2_seg_ssg",
             "pointnet2_seg_msg")


@pytest.fixture(scope="module")
def small():
    from _tiny import make_rooms

    return make_rooms(1, n=100), make_rooms(1, n=100, seed=5)


@pytest.mark.slow
def test_dual_task_train_checkpoint_predict(tmp_path, small):
    rooms, val = small
    cfg = TrainConfig(n_points=64, batch_size=2, epochs=1, save_every=0, device="cpu")
    trainer = train(cfg, tmp_path, train_rooms=rooms, val_rooms=val)
    assert {"val_seg_miou", "val_scene_miou"} <= set(trainer.history_[0])
    model = load_model(tmp_path / "last.pt")
    assert model.config == trainer.model_.config and model.config["in_channels"] == 6
    trained = trainer.model_.eval()
    x = torch.from_numpy(RoomSamples(val, n_points=64)[0]["points"][None])
    with torch.no_grad():
        a, b = model(x), trained(x)
    for key in ("seg_logits", "scene_logits"):
        torch.testing.assert_close(a[key], b[key])
    pred = predict(model, val[0], votes=1, n_points=64, batch_size=2)
    assert pred.point_probs.shape == (100, 15) and pred.scene_probs.shape == (6,)
    np.testing.assert_allclose(pred.point_probs.sum(1), 1, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "loading"), [
    ("dual_task_pointnet2", "scene"), ("dual_task_pointnet2", "point"),
    *((name, "scene") for name in BASELINES)])
def test_one_step_with_every_model(small, name, loading):
    rooms, _ = small
    cfg = dataclasses.replace(TrainConfig(model=name, n_points=32), loading=loading)
    torch.manual_seed(0)
    model = build_model(model_config_for(cfg, 15, 6))
    batch = next(iter(DataLoader(RoomSamples(rooms, n_points=32, loading=loading),
                                 batch_size=2)))
    out = DualTaskLoss()(model(batch["points"]), batch["seg"], batch["scene"])
    out["loss"].backward()
    expected = {"seg"} if "seg" in model.tasks else set()
    expected |= {"scene"} if "scene" in model.tasks else set()
    assert set(out) - {"loss"} == expected and torch.isfinite(out["loss"])
    assert all(p.grad is not None for p in model.parameters() if p.requires_grad)


@pytest.mark.slow
@pytest.mark.parametrize("model_name", ["dual_task_pointnet2", "pointnet2_seg_msg"])
def test_two_scale_with_transfer_inputs(tmp_path, small, model_name):
    # the real dual-task model (and a seg-only baseline: column batches only) with
    # columns, normals, height and the oriented frame: 2 steps, checkpoint, inference
    rooms, val = small
    cfg = TrainConfig(model=model_name, n_points=64, batch_size=3, epochs=1, save_every=0,
                      device="cpu", sampling="two_scale", columns_per_room=1,
                      features=["rgb", "room_xyz", "normals", "height"], frame="oriented")
    trainer = train(cfg, tmp_path, train_rooms=rooms, val_rooms=val)
    model = load_model(tmp_path / "last.pt")
    assert model.config["in_channels"] == 10 and model.input_spec.sampling == "two_scale"
    pred = predict(model, val[0], votes=1, n_points=64, batch_size=2)
    assert pred.point_probs.shape == (100, 15) and np.isfinite(pred.point_probs).all()
    assert (pred.scene_probs is not None) is ("scene" in model.tasks)
    assert "val_seg_miou" in trainer.history_[0]
