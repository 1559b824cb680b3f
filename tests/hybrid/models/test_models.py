"""The model contract the training and inference code rely on, for every registered model."""

from __future__ import annotations

import copy
import subprocess
import sys
import warnings

import pytest
import torch

from hybrid.errors import InputError
from hybrid.models import MODELS, build_model, ops
from hybrid.models.base import TaskStateWarning
from hybrid.models.dual_task import DualTaskPointNet2

NAMES = ("dual_task_pointnet2", "pointnet_cls", "pointnet_seg", "pointnet2_cls_msg",
         "pointnet2_seg_ssg", "pointnet2_seg_msg")
KEYS = {"dual_task_pointnet2": {"seg_logits", "scene_logits"}, "pointnet_cls": {"scene_logits"},
        "pointnet2_cls_msg": {"scene_logits"}, "pointnet_seg": {"seg_logits"},
        "pointnet2_seg_ssg": {"seg_logits"}, "pointnet2_seg_msg": {"seg_logits"}}


def points(b: int, n: int, channels: int = 6, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.cat([torch.rand(b, n, 3, generator=g) * 2 - 1,
                      torch.rand(b, n, channels, generator=g)], -1)


def check_shapes(out: dict, b: int, n: int, classes: int, scenes: int) -> None:
    for key, value in out.items():
        shape = {"seg_logits": (b, n, classes), "scene_logits": (b, scenes),
                 "point_scene_logits": (b, n, scenes)}[key]
        assert value.shape == shape, key
        assert torch.isfinite(value).all(), key


def test_registry_has_the_zoo():
    assert set(NAMES) <= set(MODELS)


@pytest.mark.parametrize("name", NAMES)
def test_config_round_trip_outputs_and_training_step(name):
    torch.manual_seed(0)
    model = build_model({"type": name, "n_classes": 5, "n_scenes": 4, "in_channels": 2})
    assert model.config["type"] == name
    twin = build_model(model.config)
    assert twin.config == model.config
    twin.load_state_dict(model.state_dict())
    assert model.tasks == tuple(t for t in ("seg", "scene")
                                if any(k.startswith(t) for k in KEYS[name]))
    x = points(2, 150, channels=2)
    out = model.train()(x)
    assert set(out) == KEYS[name]
    check_shapes(out, 2, 150, 5, 4)
    loss = sum(v.logsumexp(-1).mean() for v in out.values())
    loss.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all()
               for p in model.parameters()), "every parameter gets a finite gradient"
    model.eval()
    twin.load_state_dict(model.state_dict())
    torch.testing.assert_close(model.eval()(x), twin.eval()(x))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("n", [1, 2, 31, 33])
def test_any_number_of_points(name, n):
    model = build_model({"type": name}).eval()
    with torch.no_grad():
        check_shapes(model(points(2, n)), 2, n, 15, 6)


def test_dual_task_eval_is_deterministic_and_backends_agree():
    torch.manual_seed(0)
    model = build_model({"type": "dual_task_pointnet2"}).eval()
    x = points(2, 300, seed=1)
    with torch.no_grad():
        first, second = model(x), model(x)
        with ops.use_backend("torch"):
            plain = model(x)
    for key in first:
        assert torch.equal(first[key], second[key])
        torch.testing.assert_close(first[key], plain[key], rtol=1e-4, atol=1e-4)


def count_calls(model: torch.nn.Module, names: list[str]) -> dict[str, int]:
    calls = dict.fromkeys(names, 0)
    for name in names:
        def hook(_module, _inputs, _output, name=name):
            calls[name] += 1
        model.get_submodule(name).register_forward_hook(hook)
    return calls


SEG_MODULES = ["seg_decoder", "seg_head.mlp"]
SCENE_MODULES = ["scene_sa", "scene_head"]


def test_task_state_control_skips_disabled_branches():
    model = DualTaskPointNet2(n_classes=5, n_scenes=3, in_channels=0).eval()
    calls = count_calls(model, [*SEG_MODULES, *SCENE_MODULES, "trunk.1", "seg_levels.1"])
    x = points(2, 100, channels=0)
    assert set(model(x)) == {"seg_logits", "scene_logits"}
    assert all(v == 1 for v in calls.values())
    assert model.set_tasks(seg=False) == ("scene",) == model.tasks
    assert set(model(x)) == {"scene_logits"}
    assert calls["seg_decoder"] == calls["seg_head.mlp"] == calls["seg_levels.1"] == 1
    assert calls["scene_sa"] == calls["trunk.1"] == 2
    assert model.set_tasks(seg=True, scene=False) == ("seg",)
    assert set(model(x)) == {"seg_logits"}
    assert calls["scene_sa"] == calls["scene_head"] == 2 and calls["seg_decoder"] == 2
    with pytest.warns(TaskStateWarning, match="both tasks off: switching the scene task on"):
        assert model.set_tasks(seg=False, scene=False) == ("scene",)
    assert model.set_tasks(seg=True) == ("seg", "scene")


def test_exchange_slots_are_zero_when_the_other_branch_is_off():
    torch.manual_seed(0)
    model = DualTaskPointNet2(in_channels=0).eval()
    x = points(2, 120, channels=0)
    with torch.no_grad():
        model.set_tasks(scene=False)
        seg_only = model(x)["seg_logits"]
        model.set_tasks(scene=True)
        both = model(x)["seg_logits"]
        model.seg_decoder.layers[-1].mlp.global_linear.weight.zero_()
        no_exchange = model(x)["seg_logits"]
    assert not torch.allclose(seg_only, both)
    torch.testing.assert_close(seg_only, no_exchange)


def test_single_task_construction():
    scene_only = DualTaskPointNet2(tasks=("scene",))
    assert scene_only.tasks == ("scene",) and not hasattr(scene_only, "seg_head")
    assert scene_only.config["tasks"] == ["scene"]
    assert set(scene_only.eval()(points(2, 50))) == {"scene_logits"}
    seg_only = build_model({"type": "dual_task_pointnet2", "tasks": ["seg"]})
    assert not hasattr(seg_only, "scene_sa") and seg_only.seg_decoder.layers[-1].mlp.global_linear \
        is None
    with pytest.raises(InputError, match=r"built with tasks \('seg',\) and has no 'scene' branch"):
        seg_only.set_tasks(scene=True)
    with pytest.raises(InputError, match="cannot switch every task off: .* no scene branch"):
        seg_only.set_tasks(seg=False)
    with pytest.warns(TaskStateWarning, match="no task requested: building the scene task"):
        fallback = DualTaskPointNet2(tasks=())
    assert fallback.tasks == ("scene",) and fallback.config["tasks"] == ["scene"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_model(fallback.config)  # the stored config rebuilds without a warning
    assert DualTaskPointNet2(tasks="seg").tasks == ("seg",)


def test_point_scene_logits():
    torch.manual_seed(0)
    model = DualTaskPointNet2(n_scenes=4, point_scene=True).eval()
    x = points(2, 80)
    out = model(x)
    assert set(out) == {"seg_logits", "scene_logits", "point_scene_logits"}
    check_shapes(out, 2, 80, 15, 4)
    expected = out["point_scene_logits"].softmax(-1).mean(1).log()
    torch.testing.assert_close(out["scene_logits"], expected)
    torch.testing.assert_close(out["scene_logits"].exp().sum(-1), torch.ones(2))
    model.set_tasks(seg=False)
    out = model(x)
    assert set(out) == {"scene_logits", "point_scene_logits"}
    assert torch.allclose(out["point_scene_logits"], out["point_scene_logits"][:, :1])
    with pytest.raises(InputError, match=r"point_scene=True needs both branches .* tasks=\('scene',\)"):
        DualTaskPointNet2(tasks=("scene",), point_scene=True)


def test_baselines_have_fixed_tasks():
    cls = build_model({"type": "pointnet2_cls_msg"})
    assert cls.tasks == ("scene",)
    with pytest.raises(InputError, match="pointnet2_cls_msg was built with tasks"):
        cls.set_tasks(seg=True)
    seg = build_model({"type": "pointnet_seg"})
    with pytest.raises(InputError, match="cannot switch every task off"):
        seg.set_tasks(seg=False)


def test_input_errors():
    model = build_model({"type": "pointnet2_seg_ssg", "in_channels": 3})
    with pytest.raises(InputError, match=r"points must have shape \(B, N, 6\) = xyz \+ 3 features"
                                         r".* got \(2, 10, 9\)"):
        model(points(2, 10))
    with pytest.raises(InputError, match="points must be a torch.Tensor, got list"):
        model([[0.0] * 6])
    with pytest.raises(InputError, match=r"points are torch.float64 but the model is torch.float32"):
        model(points(2, 10, 3).double())
    with pytest.raises(InputError, match="training-mode BatchNorm needs a batch of >= 2 clouds"):
        model.train()(points(1, 10, 3))
    bad = points(2, 10, 3)
    bad[1, 4, 2] = float("nan")
    with pytest.raises(InputError, match="points contain NaN or inf"):
        model(bad)
    for key, value in (("n_classes", 0), ("n_scenes", 2.5)):
        with pytest.raises(InputError, match=f"{key} must be a positive int, got {value}"):
            build_model({"type": "pointnet_cls", key: value})
    with pytest.raises(InputError, match="in_channels must be an int >= 0 .* got -1"):
        build_model({"type": "pointnet_cls", "in_channels": -1})
    with pytest.raises(InputError, match=r"unknown task\(s\) \['rooms'\]"):
        DualTaskPointNet2(tasks=("seg", "rooms"))


def test_dense_reference_runs_the_same_model():
    # the dense reference ops (those of the widely used public PyTorch port of PointNet++)
    # and the default fast ops give the same outputs on the same weights and points, up
    # to float32 rounding (the dense ops run in float32 only)
    torch.manual_seed(0)
    model = build_model({"type": "dual_task_pointnet2"}).eval()
    x = points(2, 64, seed=3)
    with torch.no_grad():
        fast = model(x)
        with ops.use_backend("dense"):
            dense = model(x)
    check_shapes(dense, 2, 64, 15, 6)
    assert set(dense) == set(fast)
    for key in fast:
        torch.testing.assert_close(dense[key], fast[key], rtol=1e-4, atol=1e-5)


def test_copy_and_train_mode_fused_path_match_plain():
    torch.manual_seed(0)
    fused = build_model({"type": "pointnet2_seg_msg", "in_channels": 0}).double()
    plain = copy.deepcopy(fused)
    x = points(2, 90, channels=0).double()
    torch.manual_seed(5)
    a = fused.train()(x)["seg_logits"]
    torch.manual_seed(5)
    with ops.use_backend("torch"):
        b = plain.train()(x)["seg_logits"]
    torch.testing.assert_close(a, b, rtol=1e-8, atol=1e-8)
    ga = torch.autograd.grad(a.square().mean(), list(fused.parameters()))
    gb = torch.autograd.grad(b.square().mean(), list(plain.parameters()))
    for x1, x2 in zip(ga, gb, strict=True):
        torch.testing.assert_close(x1, x2, rtol=1e-6, atol=1e-8)


def test_builds_and_predicts_in_a_fresh_process():
    code = ("import torch; from hybrid.models import build_model; "
            "m = build_model({'type': 'dual_task_pointnet2'}).eval(); "
            "print(sorted(m(torch.rand(2, 40, 9))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=300)
    assert out.stdout.strip() == "['scene_logits', 'seg_logits']"


@pytest.mark.parametrize("n", [150, 37])
def test_dual_task_fused_path_matches_plain_modules(n):
    # every ball MLP of the model under the cpu backend (distinct rows with multiplicities,
    # fused kernel) against the plain modules on the padded rows: outputs, gradients of
    # every parameter, BatchNorm running statistics, in training and then in eval mode
    torch.manual_seed(0)
    fused = build_model({"type": "dual_task_pointnet2"}).double()
    plain = copy.deepcopy(fused)
    x = points(2, n, seed=4).double()
    outs = []
    for model, backend in ((fused, None), (plain, "torch")):
        torch.manual_seed(5)  # the same FPS starts and dropout masks
        with ops.use_backend(backend):
            out = model.train()(x)
            loss = out["seg_logits"].square().mean() + out["scene_logits"].square().mean()
            grads = torch.autograd.grad(loss, list(model.parameters()))
            with torch.no_grad():
                pred = model.eval()(x)
        outs.append((out, grads, pred))
    (out_a, grads_a, pred_a), (out_b, grads_b, pred_b) = outs
    for key in ("seg_logits", "scene_logits"):
        torch.testing.assert_close(out_a[key], out_b[key], rtol=1e-8, atol=1e-8)
        torch.testing.assert_close(pred_a[key], pred_b[key], rtol=1e-8, atol=1e-8)
    for (name, _), ga, gb in zip(fused.named_parameters(), grads_a, grads_b, strict=True):
        torch.testing.assert_close(ga, gb, rtol=1e-6, atol=1e-8, msg=name)
    for a, b in zip(fused.buffers(), plain.buffers(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-8, atol=1e-10)
