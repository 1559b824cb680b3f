import random

import numpy as np
import pytest
import torch

from hybrid.data.taxonomy import DEFAULT_TAXONOMY, Taxonomy
from hybrid.engine.checkpoint import (
    load_checkpoint,
    load_model,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from hybrid.engine.dataset import InputSpec
from hybrid.errors import CheckpointError
from hybrid.models.registry import build_model

INPUT_SPEC = InputSpec(features=("rgb", "room_xyz"))


@pytest.fixture
def model():
    torch.manual_seed(0)
    return build_model({"type": "tiny_dual_test", "in_channels": 6})


def _save(path, model, **kw):
    return save_checkpoint(path, model, taxonomy=DEFAULT_TAXONOMY, input_spec=INPUT_SPEC, **kw)


def test_roundtrip_with_training_state(tmp_path, model):
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    model(torch.randn(2, 16, 9))["seg_logits"].sum().backward()
    opt.step()
    sched = torch.optim.lr_scheduler.StepLR(opt, 2, 0.5)
    path = _save(tmp_path / "c.pt", model, epoch=3, train_config={"lr": 1e-3, "t": (1, 2)},
                 metrics={"miou": np.float64(0.5)}, extra={"history": [{"a": 1}]},
                 optimizer=opt, scheduler=sched, rng_state=[rng_state()])
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]  # no temporary left
    raw = torch.load(path, weights_only=True)  # plain tensors and containers only
    assert raw["format"] == "hybrid-checkpoint"
    ckpt = load_checkpoint(path, model_config=model.config, taxonomy=DEFAULT_TAXONOMY)
    assert ckpt.epoch == 3 and ckpt.input_spec == INPUT_SPEC and ckpt.taxonomy == DEFAULT_TAXONOMY
    assert ckpt.train_config == {"lr": 1e-3, "t": [1, 2]} and ckpt.metrics == {"miou": 0.5}
    assert ckpt.extra == {"history": [{"a": 1}]}
    opt2 = torch.optim.Adam(build_model(ckpt.model_config).parameters(), lr=1e-3)
    opt2.load_state_dict(ckpt.optimizer_state)
    assert ckpt.scheduler_state["step_size"] == 2
    for k, v in model.state_dict().items():
        torch.testing.assert_close(ckpt.model_state[k], v, rtol=0, atol=0)


def test_input_spec_roundtrip_and_old_checkpoints(tmp_path, model):
    from hybrid.infer import demo_model_path

    spec = InputSpec(features=("rgb", "normals", "height"), frame="oriented",
                     sampling="two_scale", column_size=1.5)
    wide = build_model({"type": "tiny_dual_test", "in_channels": spec.n_channels})
    save_checkpoint(tmp_path / "c.pt", wide, taxonomy=DEFAULT_TAXONOMY, input_spec=spec)
    assert load_checkpoint(tmp_path / "c.pt").input_spec == spec
    assert load_model(tmp_path / "c.pt").input_spec == spec
    assert load_checkpoint(demo_model_path()).model_config["in_channels"] == 6


def test_checkpoints_of_older_versions_load(tmp_path):
    """Files written before frame / sampling / column_size existed, and before the model
    config said ``n_classes`` / ``n_scenes``, load with the defaults they were trained
    with and the current key names."""
    model = build_model({"type": "tiny_dual_test", "in_channels": 6})
    save_checkpoint(tmp_path / "new.pt", model, taxonomy=DEFAULT_TAXONOMY,
                    input_spec=InputSpec())
    data = torch.load(tmp_path / "new.pt", weights_only=True)
    data["input_spec"] = {"features": ["rgb", "room_xyz"], "normalize": "floor", "scale": "unit"}
    renamed = {"n_classes": "num_classes", "n_scenes": "num_scenes"}
    data["model_config"] = {renamed.get(k, k): v for k, v in data["model_config"].items()}
    assert "num_classes" in data["model_config"]
    torch.save(data, tmp_path / "old.pt")
    old = load_checkpoint(tmp_path / "old.pt", model_config=model.config)
    assert old.input_spec == InputSpec() and old.model_config == model.config
    loaded = load_model(tmp_path / "old.pt")
    model.eval()
    x = torch.randn(2, 32, 9)
    torch.testing.assert_close(loaded(x)["seg_logits"], model(x)["seg_logits"])


def test_load_model(tmp_path, model):
    _save(tmp_path / "c.pt", model)
    loaded = load_model(tmp_path / "c.pt")
    assert not loaded.training and loaded.input_spec == INPUT_SPEC
    assert loaded.taxonomy == DEFAULT_TAXONOMY and loaded.config == model.config
    model.eval()
    x = torch.randn(2, 32, 9)
    torch.testing.assert_close(loaded(x)["seg_logits"], model(x)["seg_logits"])


def test_model_mismatch(tmp_path, model):
    _save(tmp_path / "c.pt", model)
    other = {**model.config, "in_channels": 3}
    with pytest.raises(CheckpointError, match=r"holds a different model \(in_channels: "
                                              r"checkpoint 6 vs expected 3\)"):
        load_checkpoint(tmp_path / "c.pt", model_config=other)
    # tuples and lists compare equal (configs are compared as plain JSON data)
    load_checkpoint(tmp_path / "c.pt", model_config={**model.config, "tasks": ("seg", "scene")})


def test_taxonomy_mismatch(tmp_path, model):
    _save(tmp_path / "c.pt", model)
    other = Taxonomy(scenes=("kitchen", "bath"))
    with pytest.raises(CheckpointError, match=r"trained on classes .* scenes \['bedroom'.*but "
                                              r"the data uses .*'kitchen'"):
        load_checkpoint(tmp_path / "c.pt", taxonomy=other)
    with pytest.raises(CheckpointError, match="trained on classes"):
        load_model(tmp_path / "c.pt", taxonomy=other)


def test_weights_do_not_fit(tmp_path, model):
    path = _save(tmp_path / "c.pt", model)
    data = torch.load(path, weights_only=True)
    data["model_state"].pop("seg_head.bias")
    torch.save(data, path)
    with pytest.raises(CheckpointError, match="the weights do not fit model"):
        load_model(path)


def test_weights_that_do_not_fit_are_named_on_one_line(tmp_path, model):
    # load_state_dict's first line ("Error(s) in loading state_dict for X:") says nothing;
    # the missing key it lists below must reach the one-line message
    path = _save(tmp_path / "c.pt", model)
    data = torch.load(path, weights_only=True)
    data["model_state"].pop("seg_head.bias")
    torch.save(data, path)
    with pytest.raises(CheckpointError) as info:
        load_model(path)
    message = str(info.value)
    assert "\n" not in message
    assert "Missing key(s)" in message and "seg_head.bias" in message, message


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_weights_are_refused(tmp_path, model, value):
    with torch.no_grad():
        next(model.parameters()).view(-1)[0] = value
    path = _save(tmp_path / "c.pt", model)
    with pytest.raises(CheckpointError, match=r"holds NaN or infinite weights in 1 tensor\(s\), "
                                              r"first '.+'; the training diverged"):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="NaN or infinite weights"):
        load_model(path)


class Opaque:
    """A class torch's weights-only loader does not allow."""


def test_corrupt_and_foreign_files(tmp_path, model):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "none.pt")
    path = _save(tmp_path / "c.pt", model)
    raw = path.read_bytes()
    (tmp_path / "cut.pt").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match="cannot be read .*corrupt, truncated"):
        load_checkpoint(tmp_path / "cut.pt")
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(CheckpointError, match="cannot be read .*not a torch checkpoint.*zip"):
        load_checkpoint(tmp_path / "text.pt")
    # a zip checkpoint holding a pickled object that is not plain data: torch's reason is
    # kept, its advice to load with weights_only=False is not
    torch.save({"model": Opaque()}, tmp_path / "opaque.pt")
    with pytest.raises(CheckpointError, match="weights-only loader refused it .*Opaque") as err:
        load_checkpoint(tmp_path / "opaque.pt")
    assert "weights_only" not in str(err.value) and "\n" not in str(err.value)
    torch.save({"state_dict": model.state_dict()}, tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="is not a hybrid checkpoint"):
        load_checkpoint(tmp_path / "foreign.pt")


class _Evil:
    def __reduce__(self):
        return (print, ("pickled code ran",))


def test_refuses_arbitrary_objects(tmp_path, capsys):
    torch.save({"format": "hybrid-checkpoint", "x": _Evil()}, tmp_path / "evil.pt")
    with pytest.raises(CheckpointError, match="not a plain-tensor checkpoint"):
        load_checkpoint(tmp_path / "evil.pt")
    assert "pickled code ran" not in capsys.readouterr().out


@pytest.mark.parametrize(("edit", "match"), [
    ({"version": 99}, "format version 99, newer than"),
    ({"taxonomy": {"classes": ["a"]}}, "malformed taxonomy or input spec"),
    ({"input_spec": {"features": ["xyz"], "normalize": "floor", "scale": "unit"}},
     "malformed taxonomy or input spec"),
])
def test_bad_fields(tmp_path, model, edit, match):
    path = _save(tmp_path / "c.pt", model)
    data = torch.load(path, weights_only=True)
    data.update(edit)
    torch.save(data, path)
    with pytest.raises(CheckpointError, match=match):
        load_checkpoint(path)


def test_missing_fields(tmp_path, model):
    path = _save(tmp_path / "c.pt", model)
    data = torch.load(path, weights_only=True)
    del data["input_spec"], data["epoch"]
    torch.save(data, path)
    with pytest.raises(CheckpointError, match="lacks input_spec, epoch"):
        load_checkpoint(path)


def test_rng_state_roundtrip(tmp_path, model):
    torch.manual_seed(1)
    np.random.seed(2)  # noqa: NPY002  (the global generators are what is saved)
    random.seed(3)
    _save(tmp_path / "c.pt", model, rng_state=[rng_state()])
    want = (torch.rand(3), np.random.rand(3), random.random())  # noqa: NPY002
    torch.manual_seed(9), np.random.seed(9), random.seed(9)  # noqa: NPY002
    set_rng_state(load_checkpoint(tmp_path / "c.pt").rng_state[0])
    torch.testing.assert_close(torch.rand(3), want[0])
    np.testing.assert_array_equal(np.random.rand(3), want[1])  # noqa: NPY002
    assert random.random() == want[2]
