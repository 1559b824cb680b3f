import math

import numpy as np
import pytest
import torch
from sklearn.utils.class_weight import compute_class_weight

from hybrid.engine.losses import DualTaskLoss, class_weights, dual_task_loss
from hybrid.errors import InputError


def _outputs(seed=0, b=3, n=7, c=5, s=4, point_scene=False):
    g = torch.Generator().manual_seed(seed)
    out = {"seg_logits": torch.randn(b, n, c, generator=g, requires_grad=True)}
    if point_scene:
        out["point_scene_logits"] = torch.randn(b, n, s, generator=g, requires_grad=True)
    else:
        out["scene_logits"] = torch.randn(b, s, generator=g, requires_grad=True)
    return out


def _targets(seed=0, b=3, n=7, c=5, s=4):
    g = torch.Generator().manual_seed(seed + 1)
    seg = torch.randint(0, c, (b, n), generator=g)
    seg[0, :3] = -1
    return seg, torch.randint(0, s, (b,), generator=g)


def _ce_by_hand(logits, target, weight=None):
    logits = logits.detach().reshape(-1, logits.shape[-1]).double().numpy()
    target = target.reshape(-1).numpy()
    keep = target >= 0
    logits, target = logits[keep], target[keep]
    logp = logits - np.log(np.exp(logits).sum(1, keepdims=True))
    nll = -logp[np.arange(len(target)), target]
    w = np.ones(len(target)) if weight is None else np.asarray(weight)[target]
    return float((w * nll).sum() / w.sum())


def test_ce_by_hand_and_k_weights():
    out, (seg, scene) = _outputs(), _targets()
    got = dual_task_loss(out, seg, scene, k1=0.3, k2=0.8)
    want_scene = _ce_by_hand(out["scene_logits"], scene)
    want_seg = _ce_by_hand(out["seg_logits"], seg)
    assert got["scene"].item() == pytest.approx(want_scene, rel=1e-5)
    assert got["seg"].item() == pytest.approx(want_seg, rel=1e-5)
    assert got["loss"].item() == pytest.approx(0.3 * want_scene + 0.8 * want_seg, rel=1e-5)


def test_two_class_hand_value():
    # logits (0, ln 3): p(class 1) = 3/4 -> CE = ln(4/3)
    out = {"scene_logits": torch.tensor([[0.0, math.log(3.0)]])}
    got = dual_task_loss(out, scene=torch.tensor([1]))
    assert got["loss"].item() == pytest.approx(math.log(4 / 3), rel=1e-6)


@pytest.mark.parametrize("variant", ["nll", "ce+nll"])
def test_variants_equal_ce(variant):
    seg, scene = _targets()
    ref_out, out = _outputs(), _outputs()
    ref = dual_task_loss(ref_out, seg, scene, variant="ce")
    got = dual_task_loss(out, seg, scene, variant=variant)
    for key in ("loss", "scene", "seg"):
        assert got[key].item() == pytest.approx(ref[key].item(), abs=1e-6)
    ref["loss"].backward()
    got["loss"].backward()
    for key in out:
        torch.testing.assert_close(out[key].grad, ref_out[key].grad, atol=1e-6, rtol=0)


def test_class_weights_in_loss():
    out, (seg, scene) = _outputs(), _targets()
    w_seg, w_scene = np.array([1, 2, 0.5, 3, 1.5]), np.array([0.2, 1, 4, 1])
    got = DualTaskLoss(seg_weight=w_seg, scene_weight=w_scene)(out, seg, scene)
    assert got["seg"].item() == pytest.approx(_ce_by_hand(out["seg_logits"], seg, w_seg), rel=1e-5)
    assert got["scene"].item() == pytest.approx(
        _ce_by_hand(out["scene_logits"], scene, w_scene), rel=1e-5)


def test_point_scene_targets():
    out = _outputs(point_scene=True)
    seg, scene = _targets()
    per_point = scene[:, None].expand(-1, 7).clone()
    per_point[1, 2] = -1
    got = dual_task_loss(out, seg, per_point)
    assert got["scene"].item() == pytest.approx(
        _ce_by_hand(out["point_scene_logits"], per_point), rel=1e-5)


def test_all_ignored_is_zero_with_grad():
    out = _outputs()
    seg = torch.full((3, 7), -1)
    got = dual_task_loss(out, seg, None)
    assert got["loss"].item() == 0.0 and "scene" not in got
    got["loss"].backward()
    assert torch.count_nonzero(out["seg_logits"].grad) == 0


def test_absent_output_means_absent_term():
    out = _outputs()
    del out["scene_logits"]
    seg, scene = _targets()
    got = dual_task_loss(out, seg, scene)
    assert set(got) == {"loss", "seg"}
    assert got["loss"].item() == pytest.approx(got["seg"].item())


def test_loss_errors():
    seg, scene = _targets()
    with pytest.raises(InputError, match="loss variant must be one of ce, nll, ce\\+nll, got 'mse'"):
        DualTaskLoss(variant="mse")
    with pytest.raises(InputError, match=r"k1 and k2 must lie in \[0, 1\], got k1=1.5"):
        DualTaskLoss(k1=1.5)
    with pytest.raises(InputError, match="no loss term: outputs"):
        dual_task_loss({"seg_logits": torch.zeros(3, 7, 5)}, None, scene)
    with pytest.raises(InputError, match=r"targets of shape \(3, 7\) are expected; got \(3, 6\)"):
        dual_task_loss(_outputs(), seg[:, :6], scene)
    with pytest.raises(InputError, match="need a model built with point_scene=True"):
        dual_task_loss(_outputs(), seg, scene[:, None].expand(-1, 7))


def test_balanced_weights_match_sklearn():
    y = np.array([0, 0, 0, 1, 3, 3, 3, 3, 3, 1, 0])
    counts = np.bincount(y, minlength=5)
    got = class_weights(counts, "balanced")
    ref = compute_class_weight("balanced", classes=np.array([0, 1, 3]), y=y)
    np.testing.assert_allclose(got[[0, 1, 3]], ref, rtol=1e-6)
    assert got[2] == 0 and got[4] == 0 and got.dtype == np.float32


def test_cube_root_weights_by_hand():
    got = class_weights([800, 100, 0, 1], "balanced_cbrt")
    np.testing.assert_allclose(got, [1.0, 2.0, 0.0, np.cbrt(800)], rtol=1e-6)
    assert got.dtype == np.float32


def test_weight_modes_and_errors():
    assert class_weights([1, 2], "none") is None
    np.testing.assert_array_equal(class_weights([1, 2], [0.5, 2]), [0.5, 2])
    with pytest.raises(InputError, match="must be one of none, balanced, balanced_cbrt or a list"):
        class_weights([1, 2], "inverse")
    with pytest.raises(InputError, match=r"must be 2 non-negative numbers \(one per class\), "
                                         r"got \[1.0\]"):
        class_weights([1, 2], [1.0])
    with pytest.raises(InputError, match="non-negative"):
        class_weights([1, 2], [1.0, -1.0])
