"""PointNet++ layers: the exact rewrites against the port's computation, and the fused CPU
kernel against the plain modules (values, gradients, BatchNorm running statistics)."""

from __future__ import annotations

import copy

import pytest
import torch
import torch.nn.functional as F

from hybrid.errors import InputError
from hybrid.models import ops
from hybrid.models.ops.grouped_mlp import _Balls, fused_grouped_mlp
from hybrid.models.pointnet2_layers import (
    ClassifierHead,
    FeaturePropagation,
    GlobalSetAbstraction,
    GroupedMLP,
    SegmentationDecoder,
    SetAbstraction,
    SharedMLP,
    dropout,
)


def rand(*shape, seed=0, dtype=torch.float64):
    return torch.rand(*shape, generator=torch.Generator().manual_seed(seed), dtype=dtype)


def port_grouped_mlp(mlp: SharedMLP, xyz, feats, centers, idx):
    """The public port's order: gather [x_j - c; f_j], then every layer, ReLU, then max."""
    grouped = torch.cat([ops.group(xyz, idx) - centers.unsqueeze(2), ops.group(feats, idx)], -1)
    h = grouped
    for lin, norm in zip(mlp.linears, mlp.norms, strict=True):
        h = F.relu(norm(lin(h).reshape(-1, lin.out_features)).view(*h.shape[:-1], -1))
    return h.max(2).values


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_grouped_mlp_equals_the_ports_computation(backend):
    torch.manual_seed(0)
    layer = GroupedMLP(4, (6, 5, 7)).double()
    ref = copy.deepcopy(layer)
    xyz, feats = rand(2, 33, 3), rand(2, 33, 4, seed=1)
    centers = xyz[:, :9]
    idx = ops.ball_query(xyz, centers, 0.4, 12)
    with ops.use_backend(backend):
        got = layer(xyz, feats, centers, idx)
    expected = port_grouped_mlp(ref.mlp, xyz, feats, centers, idx)
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)
    for a, b in zip(layer.buffers(), ref.buffers(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)


def fused_and_plain(widths, b, n, s, k, chunk_rows, dtype, training=True, seed=0):
    torch.manual_seed(seed)
    layer = GroupedMLP(2, widths).to(dtype)
    for norm in layer.mlp.norms:  # non-trivial affine parameters and running statistics
        # negative scales too: the last layer then pools a minimum of its input
        norm.weight.data.uniform_(0.5, 1.5).mul_(torch.randint(0, 2, norm.weight.shape) * 2 - 1)
        norm.bias.data.uniform_(-0.3, 0.3)
        norm.running_mean.uniform_(-0.1, 0.1)
        norm.running_var.uniform_(0.5, 2.0)
    plain = copy.deepcopy(layer)
    layer.train(training)
    plain.train(training)
    xyz = rand(b, n, 3, seed=seed + 1, dtype=dtype)
    feats = rand(b, n, 2, seed=seed + 2, dtype=dtype).requires_grad_()
    centers = xyz[:, :s]
    idx = ops.ball_query(xyz, centers, 0.35, k)
    weight = layer.mlp.linears[0].weight
    first = F.linear(torch.cat([xyz, feats], -1), weight)
    pooled = F.relu(fused_grouped_mlp(first, F.linear(centers, weight[:, :3]), idx,
                                      layer.mlp.linears[1:], layer.mlp.norms, training,
                                      chunk_rows=chunk_rows))
    with ops.use_backend("torch"):
        expected = plain(xyz, feats, centers, idx)
    return layer, plain, feats, pooled, expected


@pytest.mark.parametrize(("widths", "b", "n", "s", "k", "chunk_rows"), [
    ((4, 3), 2, 31, 7, 5, 8),        # chunks smaller than a ball: one ball per chunk
    ((5, 6, 4), 3, 33, 11, 9, 40),   # several balls per chunk, ragged last chunk
    ((3, 4, 5, 2), 1, 2, 2, 6, 10**6),  # nsample > N, one chunk
])
def test_fused_kernel_matches_plain_modules(widths, b, n, s, k, chunk_rows):
    layer, plain, feats, got, expected = fused_and_plain(widths, b, n, s, k, chunk_rows,
                                                         torch.float64)
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)
    grad_out = torch.randn_like(got)
    ours = torch.autograd.grad(got, [feats, *layer.parameters()], grad_out)
    theirs = torch.autograd.grad(expected, [feats, *plain.parameters()], grad_out)
    for a, e in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-9, atol=1e-9)
    for a, e in zip(layer.buffers(), plain.buffers(), strict=True):
        torch.testing.assert_close(a, e, rtol=1e-10, atol=1e-12)


def test_fused_kernel_float32_and_eval_mode():
    layer, plain, feats, got, expected = fused_and_plain((8, 8, 16), 2, 64, 16, 12, 50,
                                                         torch.float32)
    torch.testing.assert_close(got, expected, rtol=1e-4, atol=1e-4)
    grads = torch.autograd.grad(got.sum(), [feats, *layer.parameters()])
    refs = torch.autograd.grad(expected.sum(), [feats, *plain.parameters()])
    for a, e in zip(grads, refs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-3, atol=1e-3 * float(e.abs().max()))
    with torch.no_grad():
        _, _, _, got, expected = fused_and_plain((5, 7), 2, 31, 9, 6, 20, torch.float32,
                                                 training=False)
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-5)


def test_fused_kernel_eval_mode_gradients():
    layer, plain, feats, got, expected = fused_and_plain((5, 7, 3), 2, 31, 9, 6, 20,
                                                         torch.float64, training=False)
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)
    ours = torch.autograd.grad(got.sum(), [feats, *layer.parameters()])
    theirs = torch.autograd.grad(expected.sum(), [feats, *plain.parameters()])
    for a, e in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-9, atol=1e-9)


def test_distinct_rows_collapse_the_copies_of_each_balls_first_entry():
    idx = torch.tensor([[3, 1, 3, 3],    # padded ball: 3 stands for 3 rows
                        [2, 2, 2, 2],    # one neighbour: 2 stands for all 4
                        [0, 1, 2, 3],    # full ball
                        [5, 3, 5, 1]])   # a copy of the first entry between others
    balls = _Balls.of(idx, torch.float64)
    assert balls.src.tolist() == [3, 1, 2, 0, 1, 2, 3, 5, 3, 1]
    assert balls.ball.tolist() == [0, 0, 1, 2, 2, 2, 2, 3, 3, 3]
    assert balls.m.tolist() == [3, 1, 4, 1, 1, 1, 1, 2, 1, 1]
    assert balls.off.tolist() == [0, 2, 3, 7, 10] and balls.padded == 16 and balls.has_copies
    # chunks of about 3 rows, whole balls, at least one ball each
    assert balls.spans(3) == [(0, 2), (2, 3), (3, 4)]
    assert balls.spans(1) == [(0, 1), (1, 2), (2, 3), (3, 4)]
    assert balls.spans(100) == [(0, 4)]
    assert not _Balls.of(idx[2:3], torch.float64).has_copies


def after_first(layer: GroupedMLP) -> list[torch.Tensor]:
    """Parameters behind the first Linear (which the fused kernel gets applied)."""
    return [p for name, p in layer.named_parameters() if not name.startswith("mlp.linears.0.")]


def padded_reference(mlp: SharedMLP, first, centre_term, idx):
    """The plain modules on every padded row (what GroupedMLP runs off the cpu backend)."""
    return F.relu(mlp.tail(ops.group(first, idx) - centre_term.unsqueeze(2), pool_dim=2))


# balls with one neighbour (only copies), full balls (none), copies between other
# entries, a duplicate that is not the first entry (kept as its own row), clouds whose
# distinct rows are not a multiple of the chunk size
AWKWARD_IDX = torch.tensor([[[4, 4, 4, 4, 4], [0, 1, 2, 3, 5], [6, 2, 6, 6, 6]],
                            [[1, 3, 3, 1, 1], [5, 5, 5, 5, 5], [2, 0, 4, 6, 1]]])


@pytest.mark.parametrize("training", [True, False])
@pytest.mark.parametrize("chunk_rows", [1, 4, 7, 10**6])
@pytest.mark.parametrize("threads", [1, 2])
def test_distinct_rows_give_the_padded_values_gradients_and_statistics(training, chunk_rows,
                                                                       threads):
    torch.manual_seed(1)
    layer = GroupedMLP(2, (4, 6, 5)).double()
    for norm in layer.mlp.norms:  # negative scales too: the last layer then pools a minimum
        norm.weight.data.uniform_(0.5, 1.5).mul_(torch.randint(0, 2, norm.weight.shape) * 2 - 1)
        norm.bias.data.uniform_(-0.3, 0.3)
    plain = copy.deepcopy(layer).train(training)
    layer.train(training)
    first = rand(2, 7, 4, seed=3).requires_grad_()
    centre_term = rand(2, 3, 4, seed=4).requires_grad_()
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        got = F.relu(fused_grouped_mlp(first, centre_term, AWKWARD_IDX, layer.mlp.linears[1:],
                                       layer.mlp.norms, training, chunk_rows=chunk_rows))
        grad_out = rand(*got.shape, seed=5) - 0.5
        ours = torch.autograd.grad(got, [first, centre_term, *after_first(layer)], grad_out)
    finally:
        torch.set_num_threads(before)
    expected = padded_reference(plain.mlp, first, centre_term, AWKWARD_IDX)
    theirs = torch.autograd.grad(expected, [first, centre_term, *after_first(plain)],
                                 grad_out)
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)
    for a, e in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-9, atol=1e-9)
    for a, e in zip(layer.buffers(), plain.buffers(), strict=True):
        torch.testing.assert_close(a, e, rtol=1e-10, atol=1e-12)
    assert float(ours[0].abs().sum()) > 0 and float(ours[1].abs().sum()) > 0


def test_gradients_do_not_share_the_reused_backward_buffers():
    # the backward pass reuses per-thread buffers: a later, smaller call must leave the
    # gradients an earlier call returned as they were
    layer, plain, feats, got, expected = fused_and_plain((5, 6, 4, 3), 3, 33, 11, 9, 40,
                                                         torch.float64)
    ours = torch.autograd.grad(got.sum(), [feats, *layer.parameters()])
    kept = [g.clone() for g in ours]
    small = fused_and_plain((5, 6, 4, 3), 2, 9, 3, 4, 40, torch.float64, seed=1)
    torch.autograd.grad(small[3].sum(), [small[2], *small[0].parameters()])
    for a, e in zip(ours, kept, strict=True):
        assert torch.equal(a, e)
    theirs = torch.autograd.grad(expected.sum(), [feats, *plain.parameters()])
    for a, e in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-9, atol=1e-9)


def test_distinct_rows_in_prediction_mode():
    torch.manual_seed(2)
    layer = GroupedMLP(2, (4, 6, 5)).double().eval()
    for norm in layer.mlp.norms:
        norm.running_mean.uniform_(-0.1, 0.1)
        norm.running_var.uniform_(0.5, 2.0)
    first, centre_term = rand(2, 7, 4, seed=6), rand(2, 3, 4, seed=7)
    with torch.no_grad():
        got = F.relu(fused_grouped_mlp(first, centre_term, AWKWARD_IDX, layer.mlp.linears[1:],
                                       layer.mlp.norms, False, chunk_rows=3))
        expected = padded_reference(layer.mlp, first, centre_term, AWKWARD_IDX)
    torch.testing.assert_close(got, expected, rtol=1e-12, atol=1e-12)


def test_fused_kernel_errors():
    layer = GroupedMLP(0, (4, 4))
    first = torch.zeros(1, 5, 4)
    idx = torch.zeros(1, 1, 1, dtype=torch.long)
    with pytest.raises(ValueError, match="need L >= 2 layers: 0 Linear layers"):
        fused_grouped_mlp(first, torch.zeros(1, 1, 4), idx, [], layer.mlp.norms[:1], True)
    with pytest.raises(ValueError, match="more than 1 value per channel when training, got 1"):
        fused_grouped_mlp(first, torch.zeros(1, 1, 4), idx, layer.mlp.linears[1:],
                          layer.mlp.norms, True)
    with pytest.raises(InputError, match=r"idx values must lie in \[0, 5\), got \[7, 7\]"):
        fused_grouped_mlp(first, torch.zeros(1, 1, 4), idx + 7, layer.mlp.linears[1:],
                          layer.mlp.norms, False)


@pytest.mark.parametrize("n", [1, 2, 31, 33])
def test_set_abstraction_shapes_and_backend_agreement(n):
    torch.manual_seed(0)
    sa = SetAbstraction(16, (0.2, 0.5), (4, 8), ((4, 8), (4, 4, 6)), in_channels=2).double()
    plain = copy.deepcopy(sa).eval()
    sa.eval()
    xyz, feats = rand(2, n, 3), rand(2, n, 2, seed=1)
    centers, out = sa(xyz, feats)
    s = min(16, n)
    assert centers.shape == (2, s, 3) and out.shape == (2, s, sa.out_channels) == (2, s, 14)
    with ops.use_backend("torch"):
        centers2, out2 = plain(xyz, feats)
    torch.testing.assert_close(centers, centers2)
    torch.testing.assert_close(out, out2)


def test_global_set_abstraction_pools_every_point():
    torch.manual_seed(0)
    sa = GlobalSetAbstraction(2, (4, 5)).double().eval()
    xyz, feats = rand(3, 10, 3), rand(3, 10, 2, seed=1)
    out = sa(xyz, feats)
    h = F.relu(sa.pointnet.mlp.norms[0](F.linear(torch.cat([xyz, feats], -1),
                                                 sa.pointnet.mlp.linears[0].weight)
                                        .view(-1, 4))).view(3, 10, 4)
    h = sa.pointnet.mlp.norms[1](sa.pointnet.mlp.linears[1](h).view(-1, 5)).view(3, 10, 5)
    torch.testing.assert_close(out, F.relu(h.max(1).values))
    # permuting the points does not change a global feature
    torch.testing.assert_close(sa(xyz[:, [3, 1, 4, 0, 5, 9, 2, 6, 8, 7]],
                                  feats[:, [3, 1, 4, 0, 5, 9, 2, 6, 8, 7]]), out)


def test_global_feature_as_bias_equals_concatenation():
    torch.manual_seed(0)
    mlp = SharedMLP(3, (4, 2), global_channels=5).double().eval()
    x, g = rand(2, 7, 3), rand(2, 5, seed=1)
    joined = torch.cat([x, g.unsqueeze(1).expand(-1, 7, -1)], -1)
    weight = torch.cat([mlp.linears[0].weight, mlp.global_linear.weight], 1)
    h = F.relu(mlp.norms[0](F.linear(joined, weight).view(-1, 4))).view(2, 7, 4)
    expected = F.relu(mlp.norms[1](mlp.linears[1](h).view(-1, 2))).view(2, 7, 2)
    torch.testing.assert_close(mlp(x, g), expected)
    torch.testing.assert_close(mlp(x), mlp(x, torch.zeros(2, 5, dtype=torch.float64)))


def test_feature_propagation_and_decoder():
    torch.manual_seed(0)
    fp = FeaturePropagation(2 + 4, (8,)).double().eval()
    dst, src = rand(2, 33, 3), rand(2, 1, 3, seed=1)
    out = fp(dst, src, rand(2, 33, 2, seed=2), rand(2, 1, 4, seed=3))
    assert out.shape == (2, 33, 8)
    decoder = SegmentationDecoder([2, 4, 6], [(5,), (3, 3)]).double().eval()
    levels = [(rand(2, 20, 3), None), (rand(2, 8, 3, seed=1), rand(2, 8, 4, seed=2)),
              (rand(2, 2, 3, seed=3), rand(2, 2, 6, seed=4))]
    assert decoder(levels).shape == (2, 20, 3) and decoder.out_channels == 3
    with pytest.raises(ValueError, match="need one FP layer per level above the input: 3 levels"):
        SegmentationDecoder([2, 4, 6], [(5,)])


def test_classifier_head_hidden_then_classify():
    torch.manual_seed(0)
    head = ClassifierHead(6, (5, 4), 3, dropout=0.5).eval()
    x = torch.rand(4, 6)
    torch.testing.assert_close(head(x), head.classify(head.hidden(x)))
    assert head.hidden(x).shape == (4, 4) and head(x).shape == (4, 3)


@pytest.mark.parametrize("threads", [2, 3])
def test_fused_kernel_splits_work_over_threads(threads):
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        layer, plain, feats, got, expected = fused_and_plain((6, 5, 4), 3, 40, 13, 7, 30,
                                                             torch.float64)
        grad_out = torch.randn_like(got)
        ours = torch.autograd.grad(got, [feats, *layer.parameters()], grad_out)
        theirs = torch.autograd.grad(expected, [feats, *plain.parameters()], grad_out)
        with torch.no_grad():
            *_, predicted, reference = fused_and_plain((6, 5, 4), 3, 40, 13, 7, 30,
                                                       torch.float64, training=False)
    finally:
        torch.set_num_threads(before)
    torch.testing.assert_close(got, expected, rtol=1e-10, atol=1e-10)
    for a, e in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a, e, rtol=1e-9, atol=1e-9)
    torch.testing.assert_close(predicted, reference, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("p", [0.1, 0.5, 0.9])
def test_dropout_zeroes_a_fraction_p_and_rescales_the_rest(p):
    torch.manual_seed(0)
    x = torch.rand(200, 500, dtype=torch.float64).add_(1).requires_grad_()
    y = dropout(x, p, training=True)
    kept = y != 0
    # 100k Bernoulli(1 - p) draws: the kept fraction is within 5 standard deviations
    assert abs(kept.double().mean().item() - (1 - p)) < 5 * (p * (1 - p) / x.numel()) ** 0.5
    torch.testing.assert_close(y[kept], x[kept] / (1 - p))
    (grad,) = torch.autograd.grad(y.sum(), x)
    torch.testing.assert_close(grad, kept.double() / (1 - p))


def test_dropout_edge_cases():
    x = torch.randn(4, 5)
    assert dropout(x, 0.5, training=False) is x and dropout(x, 0.0, training=True) is x
    assert torch.equal(dropout(x, 1.0, training=True), torch.zeros_like(x))
