"""Fused CPU kernel of a PointNet++ ball MLP: gather -> (BatchNorm -> ReLU -> Linear)* ->
BatchNorm -> max over the ball, forward and backward, in row chunks.

This computes exactly what :class:`hybrid.models.pointnet2_layers.GroupedMLP` computes
with plain modules (training-mode BatchNorm over all rows, running statistics updated
the same way), but

* the gathered first-layer input ``x1 = P[idx] - Q`` is never stored (it is recomputed
  from the small tables P, Q when needed), nor are the ReLU outputs (recomputed from the
  pre-normalisation rows) or the last layer's normalised rows (only the max and its
  position are kept): per ball row it keeps ``w2 + ... + wL`` floats instead of about
  ``2 (w1 + ... + wL)``;
* BatchNorm + ReLU (+ max-pool, + scatter of the gradient back to P) are single numba
  passes over row chunks instead of several full-size PyTorch temporaries, so memory
  traffic and page faults drop; the Linear layers stay PyTorch GEMMs per chunk.

Used by ``GroupedMLP`` for CPU tensors under the ``cpu`` ops backend; the ``torch`` and
``dense`` backends run the plain modules, which the tests compare this against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import torch
from numba import prange

from hybrid.models.ops._common import check_index

__all__ = ["CHUNK_ROWS", "fused_grouped_mlp"]

#: Ball rows processed per chunk (rounded to whole balls): a few MB per temporary.
CHUNK_ROWS = 16384

_JIT = dict(parallel=False, fastmath=True, cache=True, nogil=True)


def _blocks(n: int) -> int:
    """Work blocks for a reduction over n items (several per thread, at least one)."""
    return max(1, min(n, 4 * numba.get_num_threads()))


@numba.njit(**_JIT)
def _gather_stats(p, q, src, out):
    """out[0] += sum, out[1] += sum of squares over rows x = p[src[g, j]] - q[g]."""
    g_total, k = src.shape
    w = p.shape[1]
    nblk = out.shape[0]
    step = (g_total + nblk - 1) // nblk
    for blk in prange(nblk):
        s = np.zeros(w)
        s2 = np.zeros(w)
        for g in range(blk * step, min(g_total, (blk + 1) * step)):
            for j in range(k):
                row = src[g, j]
                for c in range(w):
                    v = p[row, c] - q[g, c]
                    s[c] += v
                    s2[c] += v * v
        out[blk, 0] += s
        out[blk, 1] += s2


@numba.njit(**_JIT)
def _col_stats(x, out):
    """out[blk, 0] += column sums, out[blk, 1] += column sums of squares of x."""
    m, w = x.shape
    nblk = out.shape[0]
    step = (m + nblk - 1) // nblk
    for blk in prange(nblk):
        s = np.zeros(w)
        s2 = np.zeros(w)
        for i in range(blk * step, min(m, (blk + 1) * step)):
            for c in range(w):
                v = x[i, c]
                s[c] += v
                s2[c] += v * v
        out[blk, 0] += s
        out[blk, 1] += s2


@numba.njit(**_JIT)
def _gather_norm_relu(p, q, src, a, b, out):
    """out[g*k + j] = relu(a * (p[src[g, j]] - q[g]) + b) for the chunk's balls g."""
    g_total, k = src.shape
    w = p.shape[1]
    for g in prange(g_total):
        for j in range(k):
            row = src[g, j]
            for c in range(w):
                v = a[c] * (p[row, c] - q[g, c]) + b[c]
                out[g * k + j, c] = v if v > 0 else 0.0


@numba.njit(**_JIT)
def _norm_relu(x, a, b, out):
    m, w = x.shape
    for i in prange(m):
        for c in range(w):
            v = a[c] * x[i, c] + b[c]
            out[i, c] = v if v > 0 else 0.0


@numba.njit(**_JIT)
def _norm_max(x, k, a, b, out, arg):
    """out[g] = max_j (a * x[g*k + j] + b) per channel, arg[g] = its j (first maximum)."""
    g_total, w = out.shape
    for g in prange(g_total):
        for c in range(w):
            out[g, c] = a[c] * x[g * k, c] + b[c]
            arg[g, c] = 0
        for j in range(1, k):
            for c in range(w):
                v = a[c] * x[g * k + j, c] + b[c]
                if v > out[g, c]:
                    out[g, c] = v
                    arg[g, c] = j


@numba.njit(**_JIT)
def _max_sums(dout, x, arg, k, out):
    """out[blk, 0] += sum of dout, out[blk, 1] += sum of dout * x at the maxima."""
    g_total, w = dout.shape
    nblk = out.shape[0]
    step = (g_total + nblk - 1) // nblk
    for blk in prange(nblk):
        s = np.zeros(w)
        s2 = np.zeros(w)
        for g in range(blk * step, min(g_total, (blk + 1) * step)):
            for c in range(w):
                d = dout[g, c]
                s[c] += d
                s2[c] += d * x[g * k + arg[g, c], c]
        out[blk, 0] += s
        out[blk, 1] += s2


@numba.njit(**_JIT)
def _max_dx(x, dout, arg, k, coef_a, coef_b, coef_c, out):
    """BatchNorm backward of the pooled layer: dx = A dy + B x + C, dy = dout at the maxima."""
    g_total, w = dout.shape
    for g in prange(g_total):
        for j in range(k):
            for c in range(w):
                out[g * k + j, c] = coef_b[c] * x[g * k + j, c] + coef_c[c]
        for c in range(w):
            out[g * k + arg[g, c], c] += coef_a[c] * dout[g, c]


@numba.njit(**_JIT)
def _relu_grad_sums(dz, x, a, b, dy, out):
    """dy = dz where a x + b > 0 (else 0); out[blk] += (sum dy, sum dy x)."""
    m, w = x.shape
    nblk = out.shape[0]
    step = (m + nblk - 1) // nblk
    for blk in prange(nblk):
        s = np.zeros(w)
        s2 = np.zeros(w)
        for i in range(blk * step, min(m, (blk + 1) * step)):
            for c in range(w):
                xv = x[i, c]
                d = dz[i, c] if a[c] * xv + b[c] > 0 else 0.0
                dy[i, c] = d
                s[c] += d
                s2[c] += d * xv
        out[blk, 0] += s
        out[blk, 1] += s2


@numba.njit(**_JIT)
def _gather_relu_grad_sums(dz, p, q, src, a, b, dy, out):
    """As ``_relu_grad_sums`` with x = p[src] - q recomputed (first layer)."""
    g_total, k = src.shape
    w = p.shape[1]
    nblk = out.shape[0]
    step = (g_total + nblk - 1) // nblk
    for blk in prange(nblk):
        s = np.zeros(w)
        s2 = np.zeros(w)
        for g in range(blk * step, min(g_total, (blk + 1) * step)):
            for j in range(k):
                row = src[g, j]
                i = g * k + j
                for c in range(w):
                    xv = p[row, c] - q[g, c]
                    d = dz[i, c] if a[c] * xv + b[c] > 0 else 0.0
                    dy[i, c] = d
                    s[c] += d
                    s2[c] += d * xv
        out[blk, 0] += s
        out[blk, 1] += s2


@numba.njit(**_JIT)
def _norm_dx(dy, x, coef_a, coef_b, coef_c, out):
    m, w = x.shape
    for i in prange(m):
        for c in range(w):
            out[i, c] = coef_a[c] * dy[i, c] + coef_b[c] * x[i, c] + coef_c[c]


@numba.njit(**_JIT)
def _gather_norm_dx_scatter(dy, p, q, src, coef_a, coef_b, coef_c, cblock, dp, dq):
    """First layer: dx = A dy + B (p[src] - q) + C, then dp[src] += dx, dq[g] -= sum_j dx.

    Parallel over channel blocks, so no two threads touch the same entry of dp.
    """
    g_total, k = src.shape
    w = p.shape[1]
    for cb in prange((w + cblock - 1) // cblock):
        c0 = cb * cblock
        c1 = min(w, c0 + cblock)
        for g in range(g_total):
            for j in range(k):
                row = src[g, j]
                i = g * k + j
                for c in range(c0, c1):
                    d = coef_a[c] * dy[i, c] + coef_b[c] * (p[row, c] - q[g, c]) + coef_c[c]
                    dp[row, c] += d
                    dq[g, c] -= d


@dataclass
class _Layers:
    """Non-differentiable state of one call: BatchNorm buffers and settings."""

    norms: Sequence[torch.nn.BatchNorm1d]
    training: bool
    chunk_rows: int


def _momentum(norm: torch.nn.BatchNorm1d) -> float:
    """Running-statistics factor of one training step, as ``_BatchNorm.forward`` uses."""
    norm.num_batches_tracked.add_(1)
    return 1.0 / float(norm.num_batches_tracked) if norm.momentum is None else norm.momentum


def _affine(sums: np.ndarray | None, rows: int, norm: torch.nn.BatchNorm1d, training: bool):
    """Per-channel (a, b) of ``a x + b`` plus the (mean, invstd) used (float64): from the
    block sums of ``rows`` rows when training (updating the running statistics), else
    from the running statistics."""
    gamma = norm.weight.detach().double().numpy()
    beta = norm.bias.detach().double().numpy()
    if training:
        total = sums.sum(0)
        mean = total[0] / rows
        var = np.maximum(total[1] / rows - mean * mean, 0.0)
        factor = _momentum(norm)
        with torch.no_grad():
            norm.running_mean.mul_(1 - factor).add_(torch.from_numpy(mean * factor))
            norm.running_var.mul_(1 - factor).add_(
                torch.from_numpy(var * (rows / (rows - 1)) * factor))
    else:
        mean = norm.running_mean.double().numpy()
        var = norm.running_var.double().numpy()
    invstd = 1.0 / np.sqrt(var + norm.eps)
    return gamma * invstd, beta - mean * gamma * invstd, mean, invstd


def _spans(n_groups: int, k: int, chunk_rows: int):
    step = max(1, chunk_rows // k)
    return [(g0, min(n_groups, g0 + step)) for g0 in range(0, n_groups, step)]


class _FusedGroupedMLP(torch.autograd.Function):
    @staticmethod
    def forward(ctx, p, q, src, layers: _Layers, *params):  # noqa: D102
        n_layers = len(layers.norms)
        weights = params[:n_layers - 1]
        n_groups, k = src.shape
        rows = n_groups * k
        if layers.training and rows < 2:
            raise ValueError(f"BatchNorm needs more than 1 value per channel when training, "
                             f"got {rows} ball rows")
        pn, qn, sn = p.detach().numpy(), q.detach().numpy(), src.numpy()
        dtype = pn.dtype
        spans = _spans(n_groups, k, layers.chunk_rows)
        stored = []  # pre-normalisation rows of layers 2..L
        affines = []
        sums = np.zeros((_blocks(n_groups), 2, pn.shape[1]))
        if layers.training:
            _gather_stats(pn, qn, sn, sums)
        affines.append(_affine(sums, rows, layers.norms[0], layers.training))
        for li, weight in enumerate(weights, start=1):
            a, b = (v.astype(dtype) for v in affines[-1][:2])
            out = torch.empty(rows, weight.shape[0], dtype=p.dtype)
            sums = np.zeros((_blocks(rows), 2, weight.shape[0]))
            for g0, g1 in spans:
                z = np.empty((( g1 - g0) * k, weight.shape[1]), dtype)
                if li == 1:
                    _gather_norm_relu(pn, qn[g0:g1], sn[g0:g1], a, b, z)
                else:
                    _norm_relu(stored[-1][g0 * k:g1 * k].numpy(), a, b, z)
                chunk = out[g0 * k:g1 * k]
                torch.mm(torch.from_numpy(z), weight.detach().t(), out=chunk)
                if layers.training:
                    _col_stats(chunk.numpy(), sums)
            stored.append(out)
            affines.append(_affine(sums, rows, layers.norms[li], layers.training))
        a, b = (v.astype(dtype) for v in affines[-1][:2])
        pooled = np.empty((n_groups, weights[-1].shape[0]), dtype)
        arg = np.empty(pooled.shape, np.int32)
        _norm_max(stored[-1].numpy(), k, a, b, pooled, arg)
        ctx.layers, ctx.affines = layers, affines
        ctx.save_for_backward(p, q, src, torch.from_numpy(arg), *weights, *params[n_layers - 1:],
                              *stored)
        return torch.from_numpy(pooled)

    @staticmethod
    def backward(ctx, dout):  # noqa: D102
        layers, affines = ctx.layers, ctx.affines
        n_layers = len(layers.norms)
        saved = ctx.saved_tensors
        p, q, src, arg = saved[:4]
        weights = saved[4:4 + n_layers - 1]
        gammas = saved[4 + n_layers - 1:4 + 2 * n_layers - 1]
        stored = saved[4 + 3 * n_layers - 1:]
        pn, qn, sn = p.detach().numpy(), q.detach().numpy(), src.numpy()
        dtype = pn.dtype
        n_groups, k = src.shape
        rows = n_groups * k
        spans = _spans(n_groups, k, layers.chunk_rows)
        dout = dout.contiguous().numpy()
        dweights, dgammas, dbetas = [None] * (n_layers - 1), [None] * n_layers, [None] * n_layers

        def coefs(li, sums):
            """dx = A dy + B x + C of layer li from (sum dy, sum dy x); its dgamma, dbeta."""
            _, _, mean, invstd = affines[li]
            total = sums.sum(0)
            dxhat = invstd * (total[1] - mean * total[0])
            gamma = gammas[li].detach().double().numpy()
            coef_a = gamma * invstd
            coef_b = -coef_a * invstd * dxhat / rows
            coef_c = -coef_a * total[0] / rows - coef_b * mean
            dgammas[li] = torch.from_numpy(dxhat).to(p.dtype)
            dbetas[li] = torch.from_numpy(total[0]).to(p.dtype)
            return tuple(v.astype(dtype) for v in (coef_a, coef_b, coef_c))

        last = n_layers - 1
        sums = np.zeros((_blocks(n_groups), 2, dout.shape[1]))
        _max_sums(dout, stored[-1].numpy(), arg.numpy(), k, sums)
        cur = coefs(last, sums)
        dy = None  # gradient w.r.t. the normalised output of the current layer (rows)
        for li in range(last, 0, -1):
            weight = weights[li - 1].detach()
            a, b = (v.astype(dtype) for v in affines[li - 1][:2])
            x_prev = stored[li - 2].numpy() if li > 1 else None
            dy_prev = np.empty((rows, weight.shape[1]), dtype)
            sums = np.zeros((_blocks(rows), 2, weight.shape[1]))
            dweight = torch.zeros_like(weight)
            for g0, g1 in spans:
                r0, r1 = g0 * k, g1 * k
                dx = np.empty((r1 - r0, weight.shape[0]), dtype)
                x_cur = stored[li - 1][r0:r1].numpy()
                if li == last:
                    _max_dx(x_cur, dout[g0:g1], arg[g0:g1].numpy(), k, *cur, dx)
                else:
                    _norm_dx(dy[r0:r1], x_cur, *cur, dx)
                z = np.empty((r1 - r0, weight.shape[1]), dtype)
                if li > 1:
                    _norm_relu(x_prev[r0:r1], a, b, z)
                else:
                    _gather_norm_relu(pn, qn[g0:g1], sn[g0:g1], a, b, z)
                dx_t = torch.from_numpy(dx)
                dweight.addmm_(dx_t.t(), torch.from_numpy(z))
                dz = torch.mm(dx_t, weight).numpy()
                if li > 1:
                    _relu_grad_sums(dz, x_prev[r0:r1], a, b, dy_prev[r0:r1], sums)
                else:
                    _gather_relu_grad_sums(dz, pn, qn[g0:g1], sn[g0:g1], a, b, dy_prev[r0:r1], sums)
            dweights[li - 1] = dweight
            dy = dy_prev
            cur = coefs(li - 1, sums)
        dp = np.zeros(pn.shape, dtype)
        dq = np.zeros(qn.shape, dtype)
        cblock = max(1, -(-pn.shape[1] // (2 * numba.get_num_threads())))
        _gather_norm_dx_scatter(dy, pn, qn, sn, *cur, cblock, dp, dq)
        return (torch.from_numpy(dp), torch.from_numpy(dq), None, None, *dweights, *dgammas,
                *dbetas)


def _predict(p: torch.Tensor, q: torch.Tensor, src: torch.Tensor, layers: _Layers,
             weights: Sequence[torch.Tensor]) -> torch.Tensor:
    """Running-statistics forward, depth first per chunk: nothing of size (rows, w) kept."""
    pn, qn, sn = p.detach().numpy(), q.detach().numpy(), src.numpy()
    dtype = pn.dtype
    n_groups, k = src.shape
    affines = [tuple(v.astype(dtype) for v in _affine(None, 0, norm, False)[:2])
               for norm in layers.norms]
    pooled = np.empty((n_groups, weights[-1].shape[0]), dtype)
    arg = np.empty(pooled.shape, np.int32)
    for g0, g1 in _spans(n_groups, k, layers.chunk_rows):
        z = np.empty(((g1 - g0) * k, pn.shape[1]), dtype)
        _gather_norm_relu(pn, qn[g0:g1], sn[g0:g1], *affines[0], z)
        for li, weight in enumerate(weights, start=1):
            x = torch.mm(torch.from_numpy(z), weight.detach().t()).numpy()
            if li < len(weights):
                z = np.empty_like(x)
                _norm_relu(x, *affines[li], z)
        _norm_max(x, k, *affines[-1], pooled[g0:g1], arg[g0:g1])
    return torch.from_numpy(pooled)


def fused_grouped_mlp(first: torch.Tensor, centre_term: torch.Tensor, idx: torch.Tensor,
                      linears: Sequence[torch.nn.Linear], norms: Sequence[torch.nn.BatchNorm1d],
                      training: bool, chunk_rows: int = CHUNK_ROWS) -> torch.Tensor:
    """Max over each ball of the MLP's last normalised layer (before its ReLU).

    Parameters
    ----------
    first : Tensor of shape (B, N, w1)
        First Linear applied to the source points, ``W1 [xyz; feats]``.
    centre_term : Tensor of shape (B, S, w1)
        ``W1_xyz c`` of every ball centre (so the first layer's rows are
        ``first[idx] - centre_term``).
    idx : Tensor of shape (B, S, k), int64
        Ball members (validated indices into N).
    linears : sequence of Linear
        Layers 2..L (no bias), L >= 2.
    norms : sequence of BatchNorm1d
        Layers 1..L; their running statistics are updated when ``training``.
    training : bool
        Batch statistics (and running-statistics update) or running statistics.
    chunk_rows : int, default=CHUNK_ROWS
        Ball rows per processing chunk.

    Returns
    -------
    Tensor of shape (B, S, wL)
    """
    check_index(first, idx)
    if len(linears) < 1 or len(norms) != len(linears) + 1:
        raise ValueError(f"need L >= 2 layers: {len(linears)} Linear layers after the first "
                         f"and {len(norms)} BatchNorm layers given")
    b, s, k = idx.shape
    n = first.shape[1]
    src = (idx + torch.arange(b).mul_(n).view(b, 1, 1)).view(b * s, k).contiguous()
    layers = _Layers(norms=list(norms), training=training, chunk_rows=chunk_rows)
    p = first.reshape(b * n, -1).contiguous()
    q = centre_term.reshape(b * s, -1).contiguous()
    weights = [lin.weight for lin in linears]
    params = weights + [nm.weight for nm in norms] + [nm.bias for nm in norms]
    if not training and not (torch.is_grad_enabled() and any(
            t.requires_grad for t in (p, q, *params))):
        return _predict(p, q, src, layers, weights).view(b, s, -1)
    return _FusedGroupedMLP.apply(p, q, src, layers, *params).view(b, s, -1)
