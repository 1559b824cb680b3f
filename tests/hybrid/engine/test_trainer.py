import csv
import dataclasses
import json

import _tiny
import numpy as np
import pytest
import torch
import yaml

from hybrid.engine.checkpoint import load_checkpoint
from hybrid.engine.config import TrainConfig
from hybrid.engine.trainer import METRIC_COLUMNS, model_config_for, storage_decision, train
from hybrid.errors import CheckpointError, InputError


def _weights(path):
    return load_checkpoint(path).model_state


def _same_state(a, b):
    assert a.keys() == b.keys()
    return all(torch.equal(a[k], b[k]) for k in a)


# --- storage strategies: hand-made cases ------------------------------------------------

@pytest.mark.parametrize(
    ("mious", "best", "strategy", "save", "new_best"),
    [
        ({"scene": 0.1, "seg": 0.1}, {"scene": 0.0, "seg": 0.0}, "single_task", True,
         {"scene": 0.1, "seg": 0.1}),
        ({"scene": 0.1, "seg": 0.1}, {"scene": 0.0, "seg": 0.0}, "full_task", True,
         {"scene": 0.1, "seg": 0.1}),
        ({"scene": 0.5, "seg": 0.2}, {"scene": 0.4, "seg": 0.3}, "single_task", True,
         {"scene": 0.5, "seg": 0.3}),
        ({"scene": 0.5, "seg": 0.2}, {"scene": 0.4, "seg": 0.3}, "full_task", False,
         {"scene": 0.5, "seg": 0.3}),
        ({"scene": 0.4, "seg": 0.3}, {"scene": 0.4, "seg": 0.3}, "single_task", False,
         {"scene": 0.4, "seg": 0.3}),  # equal is not better
        ({"seg": 0.2}, {"scene": 0.0, "seg": 0.1}, "full_task", True,
         {"scene": 0.0, "seg": 0.2}),  # only the active task counts
        ({"seg": float("nan")}, {"scene": 0.0, "seg": 0.1}, "single_task", False,
         {"scene": 0.0, "seg": 0.1}),
        ({}, {"scene": 0.0, "seg": 0.0}, "single_task", False, {"scene": 0.0, "seg": 0.0}),
    ],
)
def test_storage_decision(mious, best, strategy, save, new_best):
    got_save, got_best = storage_decision(mious, best, strategy)
    assert got_save is save
    assert got_best == new_best


def test_storage_decision_does_not_mutate():
    best = {"scene": 0.0, "seg": 0.0}
    storage_decision({"scene": 1.0, "seg": 1.0}, best, "single_task")
    assert best == {"scene": 0.0, "seg": 0.0}


# --- model config ----------------------------------------------------------------------

def test_model_config_fills_sizes(tiny_config):
    cfg = dataclasses.replace(tiny_config, features=["rgb", "room_xyz"], loading="point")
    got = model_config_for(cfg, 15, 6)
    assert got == {"type": "tiny_dual_test", "n_classes": 15, "n_scenes": 6,
                   "in_channels": 6, "point_scene": True}


def test_model_config_contradiction(tiny_config):
    cfg = dataclasses.replace(tiny_config, model={"type": "tiny_dual_test", "in_channels": 9})
    with pytest.raises(InputError, match=r"model.in_channels=9 contradicts .* give 6"):
        model_config_for(cfg, 15, 6)


def test_model_config_unknown_type(tiny_config):
    cfg = dataclasses.replace(tiny_config, model={"type": "nope"})
    with pytest.raises(InputError, match="unknown model type 'nope'; known types: .*tiny_dual_test"):
        model_config_for(cfg, 15, 6)


def test_model_config_point_loading_needs_point_scene(tiny_config):
    from hybrid.models.registry import MODELS

    class NoPointScene(torch.nn.Module):
        def __init__(self, n_classes=15):
            super().__init__()

    MODELS["no_point_scene_test"] = NoPointScene
    try:
        cfg = dataclasses.replace(tiny_config, model={"type": "no_point_scene_test"},
                                  loading="point")
        with pytest.raises(InputError, match="point-based loading needs per-point scene"):
            model_config_for(cfg, 15, 6)
        # sizes the constructor does not take are not added
        plain = dataclasses.replace(cfg, loading="scene")
        assert model_config_for(plain, 15, 6) == {"type": "no_point_scene_test",
                                                  "n_classes": 15}
    finally:
        del MODELS["no_point_scene_test"]


# --- runs ------------------------------------------------------------------------------

def test_run_writes_everything(tmp_path, tiny_config, rooms, val_rooms):
    trainer = train(tiny_config, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    names = {p.name for p in tmp_path.iterdir()}
    assert {"config.yaml", "metrics.csv", "metrics.json", "last.pt", "best.pt",
            "epoch_0002.pt"} <= names
    assert "epoch_0001.pt" not in names  # save_every=2
    with open(tmp_path / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == METRIC_COLUMNS
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    history = json.loads((tmp_path / "metrics.json").read_text())["history"]
    assert history == json.loads(json.dumps(trainer.history_))
    for row in history:
        assert 0 <= row["val_seg_oacc"] <= 1 and 0 <= row["val_scene_miou"] <= 1
        assert row["train_loss"] == pytest.approx(row["train_loss_scene"] + row["train_loss_seg"])
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["n_points"] == 128
    last = load_checkpoint(tmp_path / "last.pt")
    assert last.epoch == 2 and last.optimizer_state is not None and len(last.rng_state) == 1
    assert last.train_config["batch_size"] == 4
    assert trainer.best_path_ == tmp_path / "best.pt"
    assert _same_state(last.model_state, {k: v.cpu() for k, v in
                                          trainer.model_.state_dict().items()})


def test_resume_is_exact(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=3, lr_step=1, lr_gamma=0.5, save_every=0)
    train(cfg, tmp_path / "full", train_rooms=rooms, val_rooms=val_rooms)
    train(dataclasses.replace(cfg, epochs=2), tmp_path / "part", train_rooms=rooms,
          val_rooms=val_rooms)
    resumed = train(cfg, tmp_path / "part", resume=True, train_rooms=rooms, val_rooms=val_rooms)
    assert _same_state(_weights(tmp_path / "full" / "last.pt"),
                       _weights(tmp_path / "part" / "last.pt"))
    full = json.loads((tmp_path / "full" / "metrics.json").read_text())
    part = json.loads((tmp_path / "part" / "metrics.json").read_text())
    for a, b in zip(full["history"], part["history"], strict=True):
        a.pop("time_s"), b.pop("time_s")
        assert a == b
    assert [r["lr"] for r in resumed.history_] == [1e-3, 5e-4, 2.5e-4]


def test_init_weights_fine_tunes(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0)
    base = train(cfg, tmp_path / "base", train_rooms=rooms, val_rooms=val_rooms)
    # zero epochs of learning would be needed to compare weights directly: instead check
    # that lr=tiny fine-tuning starts from (and barely leaves) the base weights
    tuned = dataclasses.replace(cfg, init_weights=str(tmp_path / "base" / "last.pt"), lr=1e-12,
                                seed=5, augment=dataclasses.replace(cfg.augment, enabled=False))
    out = train(tuned, tmp_path / "tuned", train_rooms=rooms, val_rooms=val_rooms)
    start = _weights(tmp_path / "base" / "last.pt")
    got = _weights(tmp_path / "tuned" / "last.pt")
    fresh = train(dataclasses.replace(tuned, init_weights=""), tmp_path / "fresh",
                  train_rooms=rooms, val_rooms=val_rooms)
    weights = [k for k in start if start[k].is_floating_point() and "running" not in k]
    assert all(torch.allclose(got[k], start[k], atol=1e-6) for k in weights)
    assert not all(torch.allclose(_weights(tmp_path / "fresh" / "last.pt")[k], start[k],
                                  atol=1e-6) for k in weights)
    assert [r["epoch"] for r in out.history_] == [1] and out.history_[0]["lr"] == 1e-12
    assert yaml.safe_load((tmp_path / "tuned" / "config.yaml").read_text())["init_weights"] \
        == str(tmp_path / "base" / "last.pt")
    assert base.history_ and fresh.history_


def test_init_weights_refuses_other_model(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0)
    train(cfg, tmp_path / "base", train_rooms=rooms, val_rooms=val_rooms)
    other = dataclasses.replace(cfg, model={"type": "tiny_dual_test", "width": 8},
                                init_weights=str(tmp_path / "base" / "last.pt"))
    with pytest.raises(CheckpointError, match=r"different model \(width: checkpoint 16 vs "
                                              r"expected 8\)"):
        train(other, tmp_path / "other", train_rooms=rooms, val_rooms=val_rooms)
    missing = dataclasses.replace(cfg, init_weights=str(tmp_path / "nope.pt"))
    with pytest.raises(CheckpointError, match="nope.pt does not exist"):
        train(missing, tmp_path / "missing", train_rooms=rooms, val_rooms=val_rooms)


def test_storage_strategies_in_runs(tmp_path, tiny_config, rooms, val_rooms):
    for strategy, rule in (("single_task", any), ("full_task", all)):
        cfg = dataclasses.replace(tiny_config, epochs=4, storage=strategy, save_every=0)
        history = train(cfg, tmp_path / strategy, train_rooms=rooms,
                        val_rooms=val_rooms).history_
        best = {"scene": 0.0, "seg": 0.0}
        for row in history:
            mious = {t: row[f"val_{t}_miou"] for t in best}
            assert row["saved_best"] == rule(mious[t] > best[t] for t in best)
            best = {t: max(best[t], mious[t]) for t in best}
        saved = [r["epoch"] for r in history if r["saved_best"]]
        if saved:
            assert load_checkpoint(tmp_path / strategy / "best.pt").epoch == saved[-1]
        else:
            assert not (tmp_path / strategy / "best.pt").exists()


def test_single_task_model(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1,
                              model={"type": "tiny_dual_test", "tasks": ["seg"]})
    trainer = train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    row = trainer.history_[0]
    assert "val_seg_miou" in row and "val_scene_miou" not in row
    assert "train_loss_scene" not in row
    assert trainer.best_ == {"scene": 0.0, "seg": row["val_seg_miou"]}


def test_point_based_loading(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, loading="point")
    trainer = train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    assert load_checkpoint(tmp_path / "last.pt").model_config["point_scene"] is True
    assert "val_scene_oacc" in trainer.history_[0]


def test_refuses_existing_run(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1)
    train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    with pytest.raises(InputError, match="already holds a run .*--resume"):
        train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    (tmp_path / "epoch_0099.pt").write_bytes(b"stale")
    (tmp_path / "notes.txt").write_text("mine")
    trainer = train(cfg, tmp_path, overwrite=True, train_rooms=rooms, val_rooms=val_rooms)
    assert len(trainer.history_) == 1
    assert not (tmp_path / "epoch_0099.pt").exists() and (tmp_path / "notes.txt").exists()


def test_no_data(tmp_path, tiny_config, rooms):
    with pytest.raises(InputError, match="no data: set data_root .* or pass train_rooms"):
        train(tiny_config, tmp_path, train_rooms=rooms)
    with pytest.raises(InputError, match="no rooms to sample from"):
        train(tiny_config, tmp_path, train_rooms=rooms, val_rooms=[])


def test_resume_without_run(tmp_path, tiny_config, rooms, val_rooms):
    with pytest.raises(InputError, match="cannot resume: .*last.pt does not exist"):
        train(tiny_config, tmp_path, resume=True, train_rooms=rooms, val_rooms=val_rooms)


def test_resume_with_other_model_is_refused(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1)
    train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    other = dataclasses.replace(cfg, epochs=2, model={"type": "tiny_dual_test", "width": 8})
    with pytest.raises(CheckpointError, match=r"different model \(width: checkpoint 16 vs "
                                              r"expected 8\)"):
        train(other, tmp_path, resume=True, train_rooms=rooms, val_rooms=val_rooms)


def test_mixed_taxonomies_refused(tmp_path, tiny_config, rooms):
    from hybrid.data.cloud import LabeledCloud
    from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy

    other = Taxonomy(classes=DEFAULT_TAXONOMY.classes, scenes=("a", "b"))
    odd = [LabeledCloud(xyz=r.xyz, rgb=r.rgb, labels=r.labels, scene=0, taxonomy=other)
           for r in rooms[:2]]
    with pytest.raises(InputError, match="different taxonomies"):
        train(tiny_config, tmp_path, train_rooms=rooms, val_rooms=odd)


def test_matmul_precision_scopes_the_run(tmp_path, tiny_config, rooms, val_rooms, monkeypatch):
    seen = []
    forward = _tiny.TinyDual.forward

    def spy(self, points):
        seen.append(torch.get_float32_matmul_precision())
        return forward(self, points)

    monkeypatch.setattr(_tiny.TinyDual, "forward", spy)
    before = torch.get_float32_matmul_precision()
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0, matmul_precision="medium")
    train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    assert seen and set(seen) == {"medium"}  # training and validation passes
    assert torch.get_float32_matmul_precision() == before
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["matmul_precision"] == "medium"


def test_config_validation():
    with pytest.raises(ValueError, match="storage must be one of single_task, full_task"):
        TrainConfig(storage="best")
    with pytest.raises(ValueError, match="matmul_precision must be one of highest, high, medium"):
        TrainConfig(matmul_precision="bf16")
    with pytest.raises(ValueError, match="k1 == 2.0, must be <= 1.0"):
        TrainConfig(k1=2.0)


# --- two-scale sampling, schedules -------------------------------------------------------

def test_batch_kinds_and_interleave():
    from hybrid.engine.trainer import batch_kinds, interleave

    assert batch_kinds("room", ("seg",)) == ("room",)
    assert batch_kinds("two_scale", ("seg", "scene")) == ("room", "column")
    assert batch_kinds("two_scale", ("scene",)) == ("room",)
    assert batch_kinds("two_scale", ("seg",)) == ("column",)
    assert interleave({"room": 1, "column": 3}) == ["column", "room", "column", "column"]
    assert interleave({"room": 2}) == ["room", "room"]
    assert interleave({"room": 0, "column": 2}) == ["column", "column"]


@pytest.mark.parametrize(("kwargs", "steps", "want"), [
    # warm-up over 1 epoch of 4 steps: 1/4, 2/4, 3/4, 4/4, then the step decay
    ({"warmup_epochs": 1, "lr_step": 1, "lr_gamma": 0.5}, [0, 1, 2, 3, 4, 8], [
        0.25, 0.5, 0.75, 1.0, 0.5, 0.25]),
    # cosine over 3 epochs of 4 steps from 1 to 0.1: step s -> 0.1 + 0.9 (1 + cos(pi s/11))/2
    ({"lr_schedule": "cosine", "lr_min": 1e-4}, [0, 11, 20], [1.0, 0.1, 0.1]),
    # warm-up of 2 steps, then the cosine over steps 2..11: step 5 is a third of the way
    ({"lr_schedule": "cosine", "warmup_epochs": 0.5}, [0, 1, 2, 5, 11],
     [0.5, 1.0, 1.0, 0.75, 0.0]),
])
def test_lr_factor_by_hand(kwargs, steps, want):
    from hybrid.engine.trainer import lr_factor

    cfg = TrainConfig(epochs=3, lr=1e-3, **kwargs)
    got = [lr_factor(cfg, s, 4) for s in steps]
    assert got == pytest.approx(want, abs=1e-12)


def test_cosine_midpoint():
    from hybrid.engine.trainer import lr_factor

    cfg = TrainConfig(epochs=2, lr=1e-3, lr_schedule="cosine", lr_min=1e-4)
    # 10 steps, the last is step 9; step 3 is a third of the way: 0.1 + 0.9 * (1 + cos(pi/3))/2
    assert lr_factor(cfg, 3, 5) == pytest.approx(0.1 + 0.9 * 0.75)


def test_two_scale_smoke_run(tmp_path, tiny_config, rooms, val_rooms, monkeypatch):
    from hybrid.engine.checkpoint import load_model
    from hybrid.engine.losses import DualTaskLoss
    from hybrid.infer import predict

    calls = []
    loss_forward = DualTaskLoss.forward

    def spy(self, outputs, seg=None, scene=None):
        calls.append((seg is not None, scene is not None, outputs["seg_logits"].shape[1]))
        return loss_forward(self, outputs, seg, scene)

    monkeypatch.setattr(DualTaskLoss, "forward", spy)
    cfg = dataclasses.replace(tiny_config, epochs=1, batch_size=6, sampling="two_scale",
                              columns_per_room=1, column_size=1.5, save_every=0,
                              column_balance="balanced_cbrt")
    trainer = train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    # one whole-room batch (scene loss only), then one column batch (seg loss only)
    assert calls == [(False, True, 128), (True, False, 128)]
    row = trainer.history_[0]
    assert row["train_loss"] == pytest.approx((row["train_loss_scene"] + row["train_loss_seg"]) / 2)
    assert 0 <= row["val_seg_miou"] <= 1 and 0 <= row["val_scene_miou"] <= 1
    ckpt = load_checkpoint(tmp_path / "last.pt")
    assert ckpt.input_spec.sampling == "two_scale" and ckpt.input_spec.column_size == 1.5
    assert ckpt.train_config["column_balance"] == "balanced_cbrt"
    loaded = load_model(tmp_path / "last.pt")
    pred = predict(loaded, val_rooms[0], n_points=64)
    assert pred.point_probs.shape == (len(val_rooms[0]), 15) and pred.scene_probs is not None
    # the in-memory model predicts as its checkpoint does (same spec, same weights)
    assert trainer.model_.input_spec == ckpt.input_spec
    again = predict(trainer.model_, val_rooms[0], n_points=64)
    np.testing.assert_allclose(again.point_probs, pred.point_probs, atol=1e-6)
    assert again.n_samples == pred.n_samples


def test_two_scale_room_seg_loss_and_single_tasks(tmp_path, tiny_config, rooms, val_rooms):
    base = dataclasses.replace(tiny_config, epochs=1, batch_size=6, sampling="two_scale",
                               columns_per_room=1, save_every=0)
    both = train(dataclasses.replace(base, room_seg_loss=True), tmp_path / "both",
                 train_rooms=rooms, val_rooms=val_rooms).history_[0]
    # seg on both batches, the scene on the whole-room one: the seg mean is over 12 samples
    assert both["train_loss"] > both["train_loss_scene"] / 2
    seg = train(dataclasses.replace(base, model={"type": "tiny_dual_test", "tasks": ["seg"]}),
                tmp_path / "seg", train_rooms=rooms, val_rooms=val_rooms).history_[0]
    assert "train_loss_scene" not in seg and "val_scene_miou" not in seg
    assert seg["train_loss"] == pytest.approx(seg["train_loss_seg"])
    scene = train(dataclasses.replace(base, model={"type": "tiny_dual_test",
                                                   "tasks": ["scene"]}),
                  tmp_path / "scene", train_rooms=rooms, val_rooms=val_rooms).history_[0]
    assert "train_loss_seg" not in scene and "val_seg_miou" not in scene


def test_two_scale_deterministic_with_warmup_and_cosine(tmp_path, tiny_config, rooms,
                                                        val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=3, sampling="two_scale", columns_per_room=2,
                              lr_schedule="cosine", warmup_epochs=1, lr_min=1e-5,
                              save_every=0)
    full = train(cfg, tmp_path / "full", train_rooms=rooms, val_rooms=val_rooms)
    train(cfg, tmp_path / "again", train_rooms=rooms, val_rooms=val_rooms)
    assert _same_state(_weights(tmp_path / "full" / "last.pt"),
                       _weights(tmp_path / "again" / "last.pt"))
    lrs = [r["lr"] for r in full.history_]
    # 6 room samples (2 batches of 4) + 12 columns (3 batches): 5 steps per epoch; epoch
    # 1 starts the warm-up at 1/5 of lr
    assert lrs[0] == pytest.approx(1e-3 / 5) and lrs[1] == pytest.approx(1e-3)
    assert lrs[2] < lrs[1]


def test_resume_two_scale_exact(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=3, sampling="two_scale", columns_per_room=2,
                              lr_schedule="step", lr_step=1, lr_gamma=0.5, warmup_epochs=0.5,
                              save_every=0)
    train(cfg, tmp_path / "full", train_rooms=rooms, val_rooms=val_rooms)
    train(dataclasses.replace(cfg, epochs=2), tmp_path / "part", train_rooms=rooms,
          val_rooms=val_rooms)
    train(cfg, tmp_path / "part", resume=True, train_rooms=rooms, val_rooms=val_rooms)
    assert _same_state(_weights(tmp_path / "full" / "last.pt"),
                       _weights(tmp_path / "part" / "last.pt"))


def test_init_weights_with_other_inputs_refused(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0)
    train(cfg, tmp_path / "base", train_rooms=rooms, val_rooms=val_rooms)
    other = dataclasses.replace(cfg, normalize="center", frame="oriented", sampling="two_scale",
                                init_weights=str(tmp_path / "base" / "last.pt"))
    # the vertical origin changes what the z channel means; the frame and the sampling
    # may change when fine-tuning
    with pytest.raises(CheckpointError, match=r"last.pt was trained on other inputs "
                       r"\(normalize: checkpoint 'floor' vs data 'center'\); set the same "
                       r"options or retrain"):
        train(other, tmp_path / "other", train_rooms=rooms, val_rooms=val_rooms)
    resumed = dataclasses.replace(cfg, epochs=2, frame="oriented")
    with pytest.raises(CheckpointError, match="trained on other inputs"):
        train(resumed, tmp_path / "base", resume=True, train_rooms=rooms, val_rooms=val_rooms)


def test_init_weights_may_change_the_sampling_and_frame(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0)
    train(cfg, tmp_path / "base", train_rooms=rooms, val_rooms=val_rooms)
    base = _weights(tmp_path / "base" / "last.pt")
    columns = dataclasses.replace(cfg, sampling="two_scale", column_size=1.5, frame="oriented",
                                  lr=1e-12, weight_decay=0.0,
                                  init_weights=str(tmp_path / "base" / "last.pt"))
    train(columns, tmp_path / "columns", train_rooms=rooms, val_rooms=val_rooms)
    tuned = load_checkpoint(tmp_path / "columns" / "last.pt")
    assert tuned.input_spec.sampling == "two_scale" and tuned.input_spec.column_size == 1.5
    assert tuned.input_spec.frame == "oriented"
    # Adam moves a weight by about lr per step: at lr 1e-12 the run still holds the weights
    # it started from (BatchNorm's running statistics do move); a random start would not
    weights = {k: v for k, v in tuned.model_state.items() if "running" not in k
               and "num_batches" not in k}
    assert all(torch.allclose(weights[k], base[k], atol=1e-9) for k in weights)


def test_normals_and_height_features_train(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=1, save_every=0, frame="oriented",
                              features=["rgb", "room_xyz", "normals", "height"],
                              cache_dir=str(tmp_path / "cache"))
    train(cfg, tmp_path / "run", train_rooms=rooms, val_rooms=val_rooms)
    ckpt = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ckpt.model_config["in_channels"] == 10
    assert ckpt.input_spec.features == ("rgb", "room_xyz", "normals", "height")
    assert len(list((tmp_path / "cache").glob("normals_*.npy"))) == len(rooms) + len(val_rooms)


def test_time_limit_stops_after_an_epoch(tmp_path, tiny_config, rooms, val_rooms):
    cfg = dataclasses.replace(tiny_config, epochs=3, save_every=0, time_limit_s=1e-9)
    trainer = train(cfg, tmp_path / "short", train_rooms=rooms, val_rooms=val_rooms)
    assert len(trainer.history_) == 1  # the first epoch always ends past the limit
    assert load_checkpoint(tmp_path / "short" / "last.pt").epoch == 1
    more = train(dataclasses.replace(cfg, time_limit_s=1e6), tmp_path / "short", resume=True,
                 train_rooms=rooms, val_rooms=val_rooms)
    assert [r["epoch"] for r in more.history_] == [1, 2, 3]
    with pytest.raises(ValueError, match="time_limit_s == -1, must be >= 0.0"):
        TrainConfig(time_limit_s=-1)


def test_resume_of_a_run_saved_with_an_epoch_step_scheduler(tmp_path, tiny_config, rooms,
                                                             val_rooms):
    # last.pt files written before per-step schedules hold StepLR's state (no lr_lambdas)
    cfg = dataclasses.replace(tiny_config, epochs=1, lr_step=1, lr_gamma=0.5, save_every=0)
    train(cfg, tmp_path, train_rooms=rooms, val_rooms=val_rooms)
    raw = torch.load(tmp_path / "last.pt", weights_only=True)
    raw["scheduler_state"] = {"step_size": 1, "gamma": 0.5, "base_lrs": [1e-3],
                              "last_epoch": 1, "_step_count": 2, "_get_lr_called_within_step":
                              False, "_last_lr": [5e-4]}
    torch.save(raw, tmp_path / "last.pt")
    resumed = train(dataclasses.replace(cfg, epochs=3), tmp_path, resume=True,
                    train_rooms=rooms, val_rooms=val_rooms)
    assert [r["lr"] for r in resumed.history_] == pytest.approx([1e-3, 5e-4, 2.5e-4])
