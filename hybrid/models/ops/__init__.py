"""PointNet++ point ops behind one contract, with interchangeable backends.

Contract (every backend; shapes are batch-first, coordinates in the model's units):

``farthest_point_sample(xyz (B, N, 3), npoint, start=0 | "random", generator=None)``
    -> (B, npoint) int64. Exact farthest point sampling; the first sample is ``start``
    (an index, the same for every cloud) or, with ``"random"``, an index per cloud drawn
    with ``torch.randint(generator=generator)``. Later samples maximise the distance to
    the samples so far (ties: lowest index).
``ball_query(xyz (B, N, 3), centers (B, S, 3), radius, nsample)`` -> (B, S, nsample) int64.
    Up to ``nsample`` points with distance <= ``radius``: **the nearest ones, in order of
    distance** (``cpu`` and ``torch``; the ``dense`` reference keeps the public port's "first by
    index"), padded with the first (nearest) hit. An empty ball -- impossible when the
    centres are points of ``xyz``, as in PointNet++ -- yields the nearest point.
    ``ball_query_multiscale`` answers several (radius, nsample) pairs with one search.
``group(features (B, N, C), idx (B, S, k))`` -> (B, S, k, C); any idx shape (B, ...) works.
``knn(xyz (B, N, 3), centers (B, S, 3), k)`` -> (B, S, k) int64, nearest first, k <= N.
``three_nn_interpolate(xyz_dst (B, N, 3), xyz_src (B, S, 3), feats_src (B, S, C))``
    -> (B, N, C): weights ``1 / (d^2 + 1e-8)`` over the 3 nearest sources (PointNet++'s
    inverse-distance interpolation with its default power p = 2), normalised to sum 1;
    fewer sources than 3 uses all of them.

Neighbour indices never carry gradients; gradients reach ``features`` / ``feats_src``
through the gathers (an ``index_select`` whose backward is one ``index_add_``). The ``cpu``
backend also has a fused ball MLP, :func:`hybrid.models.ops.grouped_mlp.fused_grouped_mlp`,
which the PointNet++ layers use under it.

Backends: ``"cpu"`` (numba FPS + scipy ``cKDTree``; CPU tensors only), ``"torch"``
(batched FPS, ``cdist``/``topk``; any device) and ``"dense"`` (the public port's dense
algorithms, for benchmarks only). The backend is chosen per call: the ``backend=``
argument, else the innermost :func:`use_backend` block, else by device -- CPU tensors
use ``"cpu"``, CUDA (any other device) tensors ``"torch"``.

>>> import torch
>>> from hybrid.models import ops
>>> xyz = torch.rand(2, 100, 3, generator=torch.Generator().manual_seed(0))
>>> centres = ops.group(xyz, ops.farthest_point_sample(xyz, 8).unsqueeze(-1)).squeeze(2)
>>> ops.ball_query(xyz, centres, radius=0.3, nsample=16).shape
torch.Size([2, 8, 16])
>>> with ops.use_backend("torch"):
...     same = ops.ball_query(xyz, centres, radius=0.3, nsample=16)
>>> bool((same == ops.ball_query(xyz, centres, 0.3, 16)).all())
True
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from types import ModuleType

import torch

from hybrid.errors import InputError
from hybrid.models.ops import cpu, dense, torch_ops
from hybrid.models.ops._common import check_count, check_index, check_points, check_radii

__all__ = [
    "BACKENDS",
    "ball_query",
    "ball_query_multiscale",
    "farthest_point_sample",
    "get_backend",
    "group",
    "knn",
    "three_nn_interpolate",
    "use_backend",
]

#: Backend name -> module implementing ``farthest_point_sample``, ``ball_query``
#: (multi-scale), ``knn``, ``group`` and ``weighted_gather_sum`` on validated inputs.
BACKENDS: dict[str, ModuleType] = {"cpu": cpu, "torch": torch_ops, "dense": dense}

_override: ContextVar[str | None] = ContextVar("hybrid_ops_backend", default=None)


def _check_name(name: str) -> str:
    if name not in BACKENDS:
        raise InputError(f"unknown ops backend {name!r}; choose one of {', '.join(BACKENDS)}")
    return name


@contextmanager
def use_backend(name: str | None) -> Iterator[str | None]:
    """Make ``name`` the backend of every op called inside the block (``None``: automatic).

    Per context (thread / asyncio task); an explicit ``backend=`` argument still wins.
    """
    token = _override.set(None if name is None else _check_name(name))
    try:
        yield name
    finally:
        _override.reset(token)


def get_backend(tensor: torch.Tensor, backend: str | None = None) -> str:
    """Name of the backend an op on ``tensor`` uses (argument > :func:`use_backend` > device)."""
    name = backend if backend is not None else _override.get()
    if name is None:
        return "cpu" if tensor.device.type == "cpu" else "torch"
    _check_name(name)
    if name == "cpu" and tensor.device.type != "cpu":
        raise InputError(f"ops backend 'cpu' needs CPU tensors, got a tensor on {tensor.device}; "
                         "use backend='torch' (or None for automatic) on accelerators")
    return name


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: int | str = 0,
                          generator: torch.Generator | None = None, *,
                          backend: str | None = None) -> torch.Tensor:
    """Indices of ``npoint`` farthest-point samples of every cloud.

    Parameters
    ----------
    xyz : Tensor of shape (B, N, 3), float
        Point coordinates.
    npoint : int
        Samples per cloud, 1 <= npoint <= N.
    start : int or "random", default=0
        First sample: an index in [0, N) for every cloud (deterministic), or
        ``"random"`` for one index per cloud drawn from ``generator``.
    generator : torch.Generator, optional
        Random source for ``start="random"`` (default: torch's global generator);
        a CPU generator works for tensors on any device.
    backend : {"cpu", "torch", "dense"}, optional
        Override of the automatic choice (see the module docstring).

    Returns
    -------
    Tensor of shape (B, npoint), int64
        On the device of ``xyz``.
    """
    check_points("xyz", xyz)
    b, n, _ = xyz.shape
    check_count("npoint", npoint, n)
    if start == "random":
        device = generator.device if generator is not None else xyz.device
        first = torch.randint(0, n, (b,), generator=generator, device=device)
    elif isinstance(start, int) and not isinstance(start, bool) and 0 <= start < n:
        first = torch.full((b,), start, dtype=torch.long)
    else:
        raise InputError(f"start must be an index in [0, {n}) or 'random', got {start!r}")
    name = get_backend(xyz, backend)
    return BACKENDS[name].farthest_point_sample(xyz, npoint, first).to(xyz.device)


def ball_query_multiscale(xyz: torch.Tensor, centers: torch.Tensor, radii: Sequence[float],
                          nsamples: Sequence[int], *,
                          backend: str | None = None) -> list[torch.Tensor]:
    """:func:`ball_query` for several scales at once (one neighbour search on ``cpu``/``torch``).

    Parameters
    ----------
    xyz : Tensor of shape (B, N, 3), float
    centers : Tensor of shape (B, S, 3), float
    radii : sequence of float
        Ball radius of every scale, > 0, in the units of ``xyz``.
    nsamples : sequence of int
        Samples per ball of every scale (may exceed N: padded); same length as ``radii``.
    backend : {"cpu", "torch", "dense"}, optional

    Returns
    -------
    list of Tensor of shape (B, S, nsample_i), int64
    """
    check_points("xyz", xyz)
    check_points("centers", centers, xyz.shape[0], device=xyz.device)
    radii, nsamples = check_radii(radii, nsamples)
    name = get_backend(xyz, backend)
    return [i.to(xyz.device) for i in BACKENDS[name].ball_query(xyz, centers, radii, nsamples)]


def ball_query(xyz: torch.Tensor, centers: torch.Tensor, radius: float, nsample: int, *,
               backend: str | None = None) -> torch.Tensor:
    """Up to ``nsample`` neighbours within ``radius`` of every centre (contract above).

    Parameters
    ----------
    xyz : Tensor of shape (B, N, 3), float
        Points searched.
    centers : Tensor of shape (B, S, 3), float
        Ball centres (usually FPS samples of ``xyz``).
    radius : float
        Ball radius, > 0, in the units of ``xyz``; points at exactly ``radius`` count.
    nsample : int
        Entries per ball (>= 1; may exceed N).
    backend : {"cpu", "torch", "dense"}, optional

    Returns
    -------
    Tensor of shape (B, S, nsample), int64
        Indices into ``xyz``; nearest first (``dense``: lowest index first), padded with
        the first entry; the nearest point when the ball is empty.
    """
    return ball_query_multiscale(xyz, centers, [radius], [nsample], backend=backend)[0]


def group(features: torch.Tensor, idx: torch.Tensor, *, backend: str | None = None) -> torch.Tensor:
    """Gather ``features`` (B, N, C) at ``idx`` (B, ...) -> (B, ..., C), differentiable.

    Parameters
    ----------
    features : Tensor of shape (B, N, C)
    idx : Tensor of shape (B, S, k) (or any (B, ...)), int64, values in [0, N)
    backend : {"cpu", "torch", "dense"}, optional

    Returns
    -------
    Tensor of shape (B, S, k, C)
    """
    check_index(features, idx)
    return BACKENDS[get_backend(features, backend)].group(features, idx)


def knn(xyz: torch.Tensor, centers: torch.Tensor, k: int, *,
        backend: str | None = None) -> torch.Tensor:
    """Indices (B, S, k) of the ``k`` nearest points of ``xyz`` to every centre, nearest first.

    Parameters
    ----------
    xyz : Tensor of shape (B, N, 3), float
    centers : Tensor of shape (B, S, 3), float
    k : int
        1 <= k <= N.
    backend : {"cpu", "torch", "dense"}, optional
    """
    check_points("xyz", xyz)
    check_points("centers", centers, xyz.shape[0], device=xyz.device)
    check_count("k", k, xyz.shape[1])
    return BACKENDS[get_backend(xyz, backend)].knn(xyz, centers, k).to(xyz.device)


def three_nn_interpolate(xyz_dst: torch.Tensor, xyz_src: torch.Tensor, feats_src: torch.Tensor,
                         *, backend: str | None = None) -> torch.Tensor:
    """Inverse-squared-distance interpolation of source features onto destination points.

    Parameters
    ----------
    xyz_dst : Tensor of shape (B, N, 3), float
        Where features are wanted.
    xyz_src : Tensor of shape (B, S, 3), float
        Where features are known.
    feats_src : Tensor of shape (B, S, C), float
        Known features; gradients flow back to them.
    backend : {"cpu", "torch", "dense"}, optional

    Returns
    -------
    Tensor of shape (B, N, C)
        ``sum_j w_j f_j / sum_j w_j`` over the min(3, S) nearest sources, with
        ``w_j = 1 / (|x - x_j|^2 + 1e-8)``.
    """
    check_points("xyz_dst", xyz_dst)
    check_points("xyz_src", xyz_src, xyz_dst.shape[0], device=xyz_dst.device)
    check_points("feats_src", feats_src, xyz_dst.shape[0], width=None, device=xyz_dst.device)
    if feats_src.shape[1] != xyz_src.shape[1]:
        raise InputError(f"feats_src has {feats_src.shape[1]} points but xyz_src has "
                         f"{xyz_src.shape[1]}; they must describe the same sources")
    impl = BACKENDS[get_backend(xyz_dst, backend)]
    idx = impl.knn(xyz_src, xyz_dst, min(3, xyz_src.shape[1])).to(xyz_dst.device)
    with torch.no_grad():
        d2 = (impl.group(xyz_src.detach(), idx) - xyz_dst.detach().unsqueeze(2)).square_().sum(-1)
        weight = d2.add_(1e-8).reciprocal_()
        weight /= weight.sum(-1, keepdim=True)
    return impl.weighted_gather_sum(feats_src, idx, weight.to(feats_src.dtype))
