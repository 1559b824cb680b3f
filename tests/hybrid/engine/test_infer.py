import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from hybrid.data.cloud import LabeledCloud
from hybrid.engine.dataset import InputSpec, room_inputs
from hybrid.errors import CheckpointError, InputError
from hybrid.infer import Prediction, demo_model_path, load_demo_model, predict
from hybrid.models.registry import build_model


class PerPoint(nn.Module):
    """Class logits of a point depend on that point only; constant scene logits; it
    records the batches it sees."""

    def __init__(self, in_channels=6, n_classes=4):
        super().__init__()
        torch.manual_seed(0)
        self.lin = nn.Linear(3 + in_channels, n_classes)
        self.scene_bias = nn.Parameter(torch.tensor([0.5, -1.0, 2.0]))
        self.config = {"in_channels": in_channels}
        self.batches = []

    def forward(self, points):
        self.batches.append(points.detach().clone())
        return {"seg_logits": self.lin(points),
                "scene_logits": self.scene_bias.expand(len(points), -1)}


def _cloud(n, seed=0):
    rng = np.random.default_rng(seed)
    return LabeledCloud(xyz=rng.uniform(0, 5, (n, 3)), rgb=rng.integers(0, 256, (n, 3)))


@pytest.mark.parametrize(("n", "n_points", "votes", "batch"), [
    (1, 16, 1, 8), (2, 16, 3, 1), (31, 16, 2, 3), (33, 16, 3, 8), (100, 100, 1, 2)])
def test_every_point_predicted_directly(n, n_points, votes, batch):
    cloud, model = _cloud(n), PerPoint()
    pred = predict(model, cloud, votes=votes, n_points=n_points, batch_size=batch)
    want = torch.softmax(model.lin(torch.from_numpy(room_inputs(cloud, InputSpec()))), -1)
    np.testing.assert_allclose(pred.point_probs, want.detach().numpy(), atol=1e-6)
    assert pred.point_probs.dtype == np.float32 and pred.point_probs.shape == (n, 4)
    np.testing.assert_allclose(pred.scene_probs, torch.softmax(model.scene_bias, 0).detach(),
                               atol=1e-6)
    chunks = -(-n // n_points)
    assert pred.n_samples == votes * chunks
    assert all(b.shape[1:] == (n_points, 9) and len(b) <= batch for b in model.batches)
    # every vote covers every point: each input row is seen at least `votes` times
    seen = torch.cat(model.batches).reshape(-1, 9).numpy()
    rows = room_inputs(cloud, InputSpec())
    counts = [(np.abs(seen - r).max(axis=1) == 0).sum() for r in rows]
    assert min(counts) >= votes
    assert pred.labels.tolist() == pred.point_probs.argmax(1).tolist() and pred.scene == 2
    assert pred.scene_name == cloud.taxonomy.scenes[2]


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 90), n_points=st.integers(1, 40), votes=st.integers(1, 3),
       max_points=st.one_of(st.none(), st.integers(1, 60)))
def test_probabilities_for_every_point(n, n_points, votes, max_points):
    pred = predict(PerPoint(), _cloud(n, seed=n), votes=votes, n_points=n_points,
                   batch_size=4, max_points=max_points)
    assert pred.point_probs.shape == (n, 4) and np.isfinite(pred.point_probs).all()
    np.testing.assert_allclose(pred.point_probs.sum(1), 1, atol=1e-5)
    anchors = n if max_points is None else min(n, max_points)
    assert pred.n_samples == votes * -(-anchors // n_points)


def test_max_points_interpolates_by_inverse_distance():
    cloud, model = _cloud(200, seed=4), PerPoint()
    pred = predict(model, cloud, votes=2, n_points=16, max_points=40)
    direct = torch.softmax(model.lin(torch.from_numpy(room_inputs(cloud, InputSpec()))), -1)
    direct = direct.detach().numpy()
    anchors = np.flatnonzero(np.isclose(pred.point_probs, direct, atol=1e-7).all(axis=1))
    assert len(anchors) == 40  # predicted directly; the others are interpolated
    rest = np.setdiff1d(np.arange(200), anchors)
    d = np.linalg.norm(cloud.xyz[rest, None] - cloud.xyz[None, anchors], axis=2)  # brute force
    nn3 = np.argsort(d, axis=1)[:, :3]
    w = 1 / np.take_along_axis(d, nn3, axis=1)
    want = (w[:, :, None] * direct[anchors[nn3]]).sum(1) / w.sum(1, keepdims=True)
    np.testing.assert_allclose(pred.point_probs[rest], want, atol=1e-6)
    np.testing.assert_allclose(pred.point_probs.sum(1), 1, atol=1e-5)
    assert pred.n_samples == 2 * 3


def test_deterministic_and_batch_invariant():
    torch.manual_seed(0)
    model = build_model({"type": "tiny_dual_test"}).eval()
    cloud = _cloud(150, seed=2)
    a = predict(model, cloud, votes=2, n_points=64, batch_size=1, seed=3)
    b = predict(model, cloud, votes=2, n_points=64, batch_size=6, seed=3)
    np.testing.assert_allclose(a.point_probs, b.point_probs, atol=1e-5)
    np.testing.assert_allclose(a.scene_probs, b.scene_probs, atol=1e-6)
    c = predict(model, cloud, votes=2, n_points=64, seed=4)
    assert not np.allclose(a.scene_probs, c.scene_probs)
    assert a.scene_probs.sum() == pytest.approx(1, abs=1e-5)


def test_task_switches_and_point_scene():
    torch.manual_seed(0)
    cloud = _cloud(50)
    seg_only = build_model({"type": "tiny_dual_test", "tasks": ["seg"]})
    pred = predict(seg_only, cloud, n_points=32)
    assert pred.scene_probs is None and pred.scene == -1 and pred.scene_name is None
    scene_only = build_model({"type": "tiny_dual_test", "tasks": ["scene"]})
    pred = predict(scene_only, cloud, n_points=32)
    assert pred.point_probs is None and pred.labels is None and pred.scene_probs.shape == (6,)
    point = build_model({"type": "tiny_dual_test", "point_scene": True})
    pred = predict(point, cloud, n_points=32)
    assert pred.scene_probs.shape == (6,)
    assert pred.scene_probs.sum() == pytest.approx(1, abs=1e-5)


def test_uses_model_input_spec_and_restores_mode():
    model = PerPoint(in_channels=3)
    model.input_spec = InputSpec(features=("rgb",))
    model.train()
    pred = predict(model, _cloud(20), n_points=8)
    assert model.training and model.batches[0].shape[-1] == 6
    assert isinstance(pred, Prediction)


def test_matmul_precision_scopes_the_forward_passes():
    seen = []

    class Spy(PerPoint):
        def forward(self, points):
            seen.append(torch.get_float32_matmul_precision())
            return super().forward(points)

    before = torch.get_float32_matmul_precision()
    cloud = _cloud(40)
    exact = predict(Spy(), cloud, n_points=16)
    medium = predict(Spy(), cloud, n_points=16, matmul_precision="medium")
    assert seen == ["highest"] * (len(seen) // 2) + ["medium"] * (len(seen) // 2)
    assert torch.get_float32_matmul_precision() == before
    np.testing.assert_allclose(medium.point_probs, exact.point_probs, atol=0.02)
    np.testing.assert_allclose(medium.scene_probs, exact.scene_probs, atol=1e-6)


def test_predict_errors():
    model = PerPoint()
    with pytest.raises(InputError, match="matmul_precision must be one of highest, high, "
                                         "medium, got 'fp16'"):
        predict(model, _cloud(4), matmul_precision="fp16")
    with pytest.raises(InputError, match="predict needs a LabeledCloud, got ndarray"):
        predict(model, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="votes == 0, must be >= 1"):
        predict(model, _cloud(4), votes=0)
    with pytest.raises(ValueError, match="max_points == 0, must be >= 1"):
        predict(model, _cloud(4), max_points=0)
    with pytest.raises(ValueError, match="batch_size == -2, must be >= 1"):
        predict(model, _cloud(4), batch_size=-2)
    with pytest.raises(TypeError, match="n_points must be an instance of"):
        predict(model, _cloud(4), n_points=2.5)
    with pytest.raises(InputError, match=r"the model takes 6 feature channels but input spec "
                                         r"\('rgb',\) gives 3"):
        predict(model, _cloud(4), input_spec=InputSpec(features=("rgb",)))
    with pytest.raises(ValueError, match="scene_samples == 0, must be >= 1"):
        predict(model, _cloud(4), scene_samples=0)
    with pytest.raises(InputError, match=r"stride must lie in \(0, column_size=2.0\] metres"):
        predict(model, _cloud(4), stride=2.5)


# --- two-scale inference: the sliding grid ----------------------------------------------

class LocalX(nn.Module):
    """Class-0 logit 10 * (the point's x channel), class-1 logit 0: a point's probability
    tells where in its column it was seen. Constant scene logits."""

    def __init__(self, tasks=("seg", "scene")):
        super().__init__()
        self.bias = nn.Parameter(torch.tensor([1.0, 0.0, -1.0]))
        self.config = {"in_channels": 0}
        self.tasks = tuple(tasks)
        self.input_spec = InputSpec(features=(), scale="none", sampling="two_scale",
                                    column_size=2.0)
        self.sizes = []

    def forward(self, points):
        self.sizes.append(points.shape)
        x = points[..., 0]
        out = {"seg_logits": torch.stack([10 * x, torch.zeros_like(x)], -1)}
        if "scene" in self.tasks:
            out["scene_logits"] = self.bias.expand(len(points), -1)
        return out


def test_sliding_grid_votes_by_hand():
    # five points on a line x = 0..4 (box centre 2): 2 m columns at stride 1 centred at
    # u = -1, 0, 1 hold {0,1,2}, {1,2,3}, {2,3,4}; the local x of point x in the column
    # at u is (x - 2) - u
    xyz = np.c_[np.arange(5.0), np.zeros(5), np.zeros(5)]
    model = LocalX()
    pred = predict(model, LabeledCloud(xyz=xyz), votes=2, n_points=3, batch_size=2,
                   scene_samples=3)

    def p(local):
        return 1 / (1 + np.exp(-10 * local))

    want = [p(-1), (p(0) + p(-1)) / 2, (p(1) + p(0) + p(-1)) / 3, (p(1) + p(0)) / 2, p(1)]
    np.testing.assert_allclose(pred.point_probs[:, 0], want, atol=1e-6)
    np.testing.assert_allclose(pred.point_probs.sum(1), 1, atol=1e-6)
    np.testing.assert_allclose(pred.scene_probs, torch.softmax(model.bias, 0).detach(),
                               atol=1e-6)
    assert pred.n_samples == 3 * 2 + 3  # columns x votes + scene samples
    assert all(size[1] == 3 for size in model.sizes)


def test_sliding_grid_covers_every_point():
    cloud = _cloud(400, seed=5)
    for tasks, scene in ((("seg", "scene"), True), (("seg",), False)):
        model = LocalX(tasks)
        pred = predict(model, cloud, votes=1, n_points=32, max_points=300, stride=0.7)
        assert pred.point_probs.shape == (400, 2) and np.isfinite(pred.point_probs).all()
        np.testing.assert_allclose(pred.point_probs.sum(1), 1, atol=1e-5)
        assert (pred.scene_probs is not None) is scene
    scene_only = predict(LocalX(("scene",)), cloud, n_points=32)
    assert scene_only.point_probs is None and scene_only.n_samples == 8


def test_missing_demo_model(monkeypatch, tmp_path):
    monkeypatch.setattr("hybrid.infer.demo_model_path", lambda: tmp_path / "none.pt")
    with pytest.raises(CheckpointError, match="demo model .* is missing; create it with "
                                              "scripts/train_demo_model.sh"):
        load_demo_model()
    assert demo_model_path().name == "demo_model.pt"


def test_labeler_builds_the_training_features(tmp_path):
    # a two-scale checkpoint with normals and height: HybridLabeler predicts exactly what
    # predict() does with the checkpoint's spec (and gives colourless clouds neutral grey)
    from hybrid.data.taxonomy import DEFAULT_TAXONOMY
    from hybrid.engine.checkpoint import save_checkpoint
    from hybrid.pipeline import HybridLabeler, PipelineConfig

    spec = InputSpec(features=("rgb", "normals", "height"), frame="oriented",
                     sampling="two_scale", column_size=1.5)
    torch.manual_seed(0)
    model = build_model({"type": "tiny_dual_test", "in_channels": spec.n_channels})
    save_checkpoint(tmp_path / "m.pt", model, taxonomy=DEFAULT_TAXONOMY, input_spec=spec)
    config = PipelineConfig(mode="point_argmax")
    config.rules.enabled = False
    config.inference.max_points = None
    labeler = HybridLabeler.from_files(tmp_path / "m.pt", config=config)
    assert labeler.model.input_spec == spec
    xyz = _cloud(400, seed=3).xyz
    with pytest.warns(UserWarning, match="has no colours"):
        result = labeler.label(LabeledCloud(xyz=xyz))
    grey = LabeledCloud(xyz=xyz, rgb=np.full((400, 3), 128, np.uint8))
    inf = config.inference
    want = predict(labeler.model, grey, votes=inf.votes, n_points=inf.n_points,
                   batch_size=inf.batch_size, seed=inf.seed)
    np.testing.assert_allclose(result.point_probs, want.point_probs, atol=1e-6)
