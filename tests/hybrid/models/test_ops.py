"""The ops contract: every backend against brute-force NumPy references and each other."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from hybrid.errors import InputError
from hybrid.models import ops

FAST = ("cpu", "torch")
ALL = tuple(ops.BACKENDS)
SIZES = (1, 2, 31, 33)


def cloud(b: int, n: int, seed: int = 0, dtype=torch.float32) -> torch.Tensor:
    return torch.rand(b, n, 3, generator=torch.Generator().manual_seed(seed), dtype=dtype)


def bf_fps(xyz: np.ndarray, npoint: int, start: int) -> np.ndarray:
    """Farthest point sampling by definition, float64, ties to the lowest index."""
    out = [start]
    nearest = np.full(len(xyz), np.inf)
    for _ in range(npoint - 1):
        nearest = np.minimum(nearest, ((xyz - xyz[out[-1]]) ** 2).sum(1))
        out.append(int(np.argmax(nearest)))
    return np.array(out)


def bf_ball(xyz: np.ndarray, centers: np.ndarray, radius: float, nsample: int,
            by_index: bool = False) -> np.ndarray:
    """Up to nsample in-ball points (nearest first, or lowest index first), padded."""
    out = np.empty((len(centers), nsample), np.int64)
    for s, c in enumerate(centers):
        d = np.linalg.norm(xyz.astype(np.float64) - c, axis=1)
        order = np.arange(len(xyz)) if by_index else np.argsort(d, kind="stable")
        hits = order[d[order] <= radius][:nsample]
        if not hits.size:
            hits = np.array([np.argmin(d)])
        out[s] = np.concatenate([hits, np.full(nsample - len(hits), hits[0])])
    return out


def bf_knn(xyz: np.ndarray, centers: np.ndarray, k: int) -> np.ndarray:
    d = np.linalg.norm(xyz[None].astype(np.float64) - centers[:, None], axis=2)
    return np.argsort(d, axis=1, kind="stable")[:, :k]


def bf_interpolate(dst: np.ndarray, src: np.ndarray, feats: np.ndarray) -> np.ndarray:
    idx = bf_knn(src, dst, min(3, len(src)))
    d2 = ((src[idx] - dst[:, None]) ** 2).sum(-1)
    w = 1.0 / (d2 + 1e-8)
    w /= w.sum(1, keepdims=True)
    return (feats[idx] * w[..., None]).sum(1)


@pytest.mark.parametrize("backend", ALL)
@pytest.mark.parametrize("n", SIZES)
def test_fps_matches_definition(backend, n):
    xyz = cloud(2, n, seed=n)
    npoint = max(1, n // 2 + 1)
    got = ops.farthest_point_sample(xyz, npoint, backend=backend)
    assert got.shape == (2, npoint) and got.dtype == torch.int64
    for b in range(2):
        np.testing.assert_array_equal(got[b].numpy(), bf_fps(xyz[b].double().numpy(), npoint, 0))


def test_fps_start_zero_is_deterministic_and_backends_agree():
    xyz = cloud(3, 200, seed=1)
    runs = [ops.farthest_point_sample(xyz, 50, backend=b) for b in (*ALL, *ALL)]
    assert all(torch.equal(runs[0], r) for r in runs)
    assert (runs[0][:, 0] == 0).all()
    assert all(len(set(row.tolist())) == 50 for row in runs[0])


@pytest.mark.parametrize("backend", ALL)
def test_fps_ties_go_to_the_lowest_index(backend):
    # an integer grid (exact float32 distances) is full of ties; the shuffled copy puts
    # the tied points in another index order
    grid = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    order = np.random.default_rng(0).permutation(len(grid))
    for pts in (grid, grid[order]):
        xyz = torch.from_numpy(pts).float()[None]
        got = ops.farthest_point_sample(xyz, 40, start=62, backend=backend)[0].numpy()
        np.testing.assert_array_equal(got, bf_fps(pts, 40, 62))


def test_fps_integer_and_random_start():
    xyz = cloud(4, 40, seed=2)
    assert (ops.farthest_point_sample(xyz, 5, start=7)[:, 0] == 7).all()
    first = [ops.farthest_point_sample(xyz, 5, "random", torch.Generator().manual_seed(3),
                                       backend=b) for b in ALL]
    assert all(torch.equal(first[0], f) for f in first)
    expected = torch.randint(0, 40, (4,), generator=torch.Generator().manual_seed(3))
    assert torch.equal(first[0][:, 0], expected)


@pytest.mark.parametrize("backend", FAST)
@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("nsample", [1, 5, 40])
def test_ball_query_matches_brute_force(backend, n, nsample):
    xyz = cloud(2, n, seed=10 + n)
    centers = cloud(2, 7, seed=99)  # not subsets of xyz: empty balls happen
    for radius in (0.05, 0.3, 2.0):
        got = ops.ball_query(xyz, centers, radius, nsample, backend=backend)
        assert got.shape == (2, 7, nsample) and got.dtype == torch.int64
        for b in range(2):
            np.testing.assert_array_equal(
                got[b].numpy(), bf_ball(xyz[b].numpy(), centers[b].double().numpy(), radius,
                                        nsample))


@pytest.mark.parametrize("n", SIZES)
def test_dense_ball_query_keeps_the_ports_index_order(n):
    xyz = cloud(2, n, seed=20 + n)
    centers = cloud(2, 5, seed=98)
    got = ops.ball_query(xyz, centers, 0.4, 6, backend="dense")
    for b in range(2):
        np.testing.assert_array_equal(
            got[b].numpy(), bf_ball(xyz[b].numpy(), centers[b].double().numpy(), 0.4, 6,
                                    by_index=True))


def test_ball_query_counts_points_on_the_radius():
    xyz = torch.tensor([[[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0, 0.25, 0]]])
    centers = torch.zeros(1, 1, 3)
    for backend in ALL:
        got = ops.ball_query(xyz, centers, 0.5, 4, backend=backend)[0, 0].tolist()
        assert sorted(set(got)) == [0, 1, 3], backend


def test_ball_query_empty_ball_gives_nearest_point():
    xyz = torch.tensor([[[0.0, 0, 0], [1.0, 1, 1], [3.0, 0, 0]]])
    centers = torch.tensor([[[2.9, 0.1, 0.0]]])
    for backend in ALL:
        assert ops.ball_query(xyz, centers, 0.01, 4, backend=backend).tolist() == [[[2] * 4]]


def test_multiscale_equals_single_scales():
    xyz = cloud(2, 300, seed=4)
    centers = ops.group(xyz, ops.farthest_point_sample(xyz, 64).unsqueeze(-1)).squeeze(2)
    radii, nsamples = (0.1, 0.2, 0.4), (16, 32, 64)
    for backend in ALL:
        multi = ops.ball_query_multiscale(xyz, centers, radii, nsamples, backend=backend)
        for got, r, k in zip(multi, radii, nsamples, strict=True):
            assert torch.equal(got, ops.ball_query(xyz, centers, r, k, backend=backend))


@pytest.mark.parametrize("backend", ALL)
@pytest.mark.parametrize("n", SIZES)
def test_knn_matches_brute_force(backend, n):
    xyz = cloud(2, n, seed=30 + n)
    centers = cloud(2, 9, seed=97)
    k = min(3, n)
    got = ops.knn(xyz, centers, k, backend=backend)
    for b in range(2):
        np.testing.assert_array_equal(got[b].numpy(),
                                      bf_knn(xyz[b].numpy(), centers[b].double().numpy(), k))


@pytest.mark.parametrize("backend", ALL)
def test_group_gathers_and_backpropagates(backend):
    feats = torch.randn(2, 11, 4, dtype=torch.float64, requires_grad=True)
    idx = torch.randint(0, 11, (2, 5, 3), generator=torch.Generator().manual_seed(0))
    out = ops.group(feats, idx, backend=backend)
    expected = torch.stack([feats[b][idx[b]] for b in range(2)])
    assert torch.equal(out, expected)
    (grad,) = torch.autograd.grad(out, feats, torch.ones_like(out))
    counts = torch.stack([torch.bincount(idx[b].reshape(-1), minlength=11) for b in range(2)])
    assert torch.equal(grad, counts.unsqueeze(-1).double().expand(-1, -1, 4))


@pytest.mark.parametrize("backend", ALL)
@pytest.mark.parametrize("s", [1, 2, 3, 31])
def test_three_nn_interpolate_matches_reference(backend, s):
    dst, src = cloud(2, 33, seed=5, dtype=torch.float64), cloud(2, s, seed=6, dtype=torch.float64)
    feats = torch.randn(2, s, 4, dtype=torch.float64, requires_grad=True)
    got = ops.three_nn_interpolate(dst, src, feats, backend=backend)
    for b in range(2):
        np.testing.assert_allclose(got[b].detach().numpy(), bf_interpolate(
            dst[b].numpy(), src[b].numpy(), feats[b].detach().numpy()), rtol=1e-10)
    if s <= 3:  # the map is linear in feats; a few sources suffice for gradcheck
        assert torch.autograd.gradcheck(
            lambda f: ops.three_nn_interpolate(dst[:, :5], src, f, backend=backend), (feats,))


def test_interpolation_reproduces_source_values_at_sources():
    src = cloud(1, 20, seed=7, dtype=torch.float64)
    feats = torch.randn(1, 20, 3, dtype=torch.float64)
    np.testing.assert_allclose(ops.three_nn_interpolate(src, src, feats), feats, atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 40), s=st.integers(1, 12), nsample=st.integers(1, 50),
       radius=st.floats(0.01, 1.5), seed=st.integers(0, 2**16))
def test_backends_agree_with_brute_force(n, s, nsample, radius, seed):
    xyz, centers = cloud(1, n, seed), cloud(1, s, seed + 1)
    expected = bf_ball(xyz[0].numpy(), centers[0].double().numpy(), radius, nsample)
    for backend in FAST:
        got = ops.ball_query(xyz, centers, radius, nsample, backend=backend)[0].numpy()
        np.testing.assert_array_equal(got, expected)


def test_backend_selection_and_override():
    xyz = cloud(1, 10)
    assert ops.get_backend(xyz) == "cpu"
    assert ops.get_backend(torch.empty(1, 1, 3, device="meta")) == "torch"
    with ops.use_backend("dense"):
        assert ops.get_backend(xyz) == "dense"
        assert ops.get_backend(xyz, "torch") == "torch"
        with ops.use_backend(None):
            assert ops.get_backend(xyz) == "cpu"
    assert ops.get_backend(xyz) == "cpu"


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_uses_torch_backend_and_matches_cpu():
    xyz = cloud(2, 500, seed=8)
    centers = ops.group(xyz, ops.farthest_point_sample(xyz, 64).unsqueeze(-1)).squeeze(2)
    cuda = ops.ball_query(xyz.cuda(), centers.cuda(), 0.2, 16)
    assert cuda.is_cuda and torch.equal(cuda.cpu(), ops.ball_query(xyz, centers, 0.2, 16))
    assert torch.equal(ops.farthest_point_sample(xyz.cuda(), 64).cpu(),
                       ops.farthest_point_sample(xyz, 64))


def test_errors_say_what_was_wrong():
    xyz = cloud(2, 10)
    with pytest.raises(InputError, match="unknown ops backend 'gpu'; choose one of cpu, torch"):
        ops.get_backend(xyz, "gpu")
    with pytest.raises(InputError, match="unknown ops backend"), ops.use_backend("fast"):
        pass
    with pytest.raises(InputError, match="backend 'cpu' needs CPU tensors, got a tensor on meta"):
        ops.farthest_point_sample(torch.empty(1, 4, 3, device="meta"), 2, backend="cpu")
    with pytest.raises(InputError, match=r"xyz must have shape \(B, n, 3\), got \(10, 3\)"):
        ops.farthest_point_sample(xyz[0], 2)
    with pytest.raises(InputError, match="xyz must be a torch.Tensor, got ndarray"):
        ops.farthest_point_sample(xyz.numpy(), 2)
    with pytest.raises(InputError, match="xyz must be a floating-point tensor, got torch.int64"):
        ops.farthest_point_sample(xyz.long(), 2)
    with pytest.raises(InputError, match="xyz has no points"):
        ops.farthest_point_sample(xyz[:, :0], 1)
    with pytest.raises(InputError, match=r"npoint=11 exceeds the 10 points available"):
        ops.farthest_point_sample(xyz, 11)
    with pytest.raises(InputError, match="npoint must be a positive int, got 0"):
        ops.farthest_point_sample(xyz, 0)
    with pytest.raises(InputError, match=r"start must be an index in \[0, 10\) or 'random'"):
        ops.farthest_point_sample(xyz, 2, start=10)
    with pytest.raises(InputError, match="centers has batch size 1, expected 2"):
        ops.ball_query(xyz, xyz[:1], 0.1, 4)
    with pytest.raises(InputError, match="centers is on meta but the points are on cpu"):
        ops.ball_query(xyz, torch.empty(2, 3, 3, device="meta"), 0.1, 4)
    with pytest.raises(InputError, match="radii must be positive finite numbers"):
        ops.ball_query(xyz, xyz, 0.0, 4)
    with pytest.raises(InputError, match="radii must be positive finite numbers"):
        ops.ball_query(xyz, xyz, float("inf"), 4)
    with pytest.raises(InputError, match="nsample must be a positive int, got 2.5"):
        ops.ball_query(xyz, xyz, 0.1, 2.5)
    with pytest.raises(InputError, match="need one nsample per radius"):
        ops.ball_query_multiscale(xyz, xyz, [0.1, 0.2], [4])
    with pytest.raises(InputError, match="k=11 exceeds the 10 points available"):
        ops.knn(xyz, xyz, 11)
    with pytest.raises(InputError, match="feats_src has 3 points but xyz_src has 10"):
        ops.three_nn_interpolate(xyz, xyz, torch.zeros(2, 3, 4))


def test_group_index_errors():
    feats = torch.zeros(2, 5, 3)
    with pytest.raises(InputError, match=r"idx must be an int64 tensor of shape \(B, \.\.\.\), "
                                         "got torch.int32"):
        ops.group(feats, torch.zeros(2, 3, dtype=torch.int32))
    with pytest.raises(InputError, match="idx must be an int64 tensor .* got list"):
        ops.group(feats, [[0]])
    with pytest.raises(InputError, match=r"idx \(batch 1, on cpu\) must match features"):
        ops.group(feats, torch.zeros(1, 3, dtype=torch.long))
    with pytest.raises(InputError, match=r"idx values must lie in \[0, 5\), got \[0, 5\]"):
        ops.group(feats, torch.tensor([[0, 5], [1, 2]]))
    with pytest.raises(InputError, match=r"idx values must lie in \[0, 5\), got \[-1, 2\]"):
        ops.group(feats, torch.tensor([[0, -1], [1, 2]]))
