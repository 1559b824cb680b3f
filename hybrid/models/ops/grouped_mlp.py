"""Fused CPU kernel of a PointNet++ ball MLP: gather -> (BatchNorm -> ReLU -> Linear)* ->
BatchNorm -> max over the ball, forward and backward, in chunks of balls.

It computes exactly what :class:`hybrid.models.pointnet2_layers.GroupedMLP` computes with
plain modules (training-mode BatchNorm over all rows, running statistics updated the
same way, eval mode with running statistics), but keeps far less and computes each
distinct ball row once:

* **padding copies are one weighted row**: a ball query with fewer than ``nsample``
  neighbours pads its row with copies of the first one. A copy has the same values as
  its original in every layer, max-pooling ignores duplicates, and every gradient sum
  over rows (BatchNorm's, the weights', the gather's scatter) is linear in the row's
  gradient. So each ball keeps its distinct entries (in their order) and the first
  carries a multiplicity ``m`` = 1 + its copies: BatchNorm's batch mean and variance are
  the ``m``-weighted ones over the padded row count, and in the backward pass a row's
  gradient is the sum over its copies (the terms BatchNorm's backward adds to every
  row are multiplied by ``m``). Values and gradients are the padded computation's, to
  float rounding; the work is proportional to the distinct rows (in 4096-point room
  samples 35-60 % of the rows of the 0.05 and 0.1 balls are copies, in volume-filling
  inputs most rows of every small-radius ball);
* the first layer's rows ``x_0 = P[idx] - Q`` are re-gathered from the small tables P
  (per point) and Q (per centre) whenever needed, never stored;
* ReLU outputs are recomputed from the pre-normalisation rows they came from;
* the last layer keeps only, per ball and channel, its extreme (the max, or the min
  where the BatchNorm scale is negative) and its position; its backward is rewritten so
  that it needs no rows of its own (see :class:`_FusedGroupedMLP`), which also halves
  that layer's backward GEMMs.

So a ``[w0, w1, w2]`` MLP keeps ``w1`` floats per distinct ball row for the backward pass
instead of about ``2 (w0 + w1 + w2)`` per padded row. BatchNorm/ReLU/pool/scatter are
single numba passes over chunks (no full-size temporaries); the Linear layers are
PyTorch GEMMs per chunk. Each kernel call is split over ``torch.get_num_threads()``
threads of one persistent pool (:mod:`hybrid.models.ops._threads`; the kernels release
the GIL; each thread owns its balls or clouds), so ``torch.set_num_threads(1)`` makes
everything serial. numba's own ``parallel=True`` is avoided on purpose: its OpenMP
backend is a second OpenMP runtime beside torch's, after which torch's CPU ops ran
20-50x slower (measured on a 2-core VM). torch's OpenMP workers, when they spin after
each op (``OMP_WAIT_POLICY`` ACTIVE, or the runtime's default spin), take cores from
these threads; the ``hybrid`` command runs with PASSIVE (:mod:`hybrid.cli`).

Used by ``GroupedMLP`` for CPU tensors under the ``cpu`` ops backend; the ``torch`` and
``dense`` backends run the plain modules, which the tests compare this against.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np
import torch

from hybrid.models.ops._common import check_index
from hybrid.models.ops._threads import kernel_threads, run_parts

__all__ = ["CHUNK_ROWS", "fused_grouped_mlp"]

#: Distinct ball rows processed per chunk (rounded to whole balls): a few MB per temporary.
CHUNK_ROWS = 16384

_JIT = dict(fastmath=True, cache=True, nogil=True)


# Rows are in ball order: ball g owns rows off[g]:off[g + 1] of the distinct-row arrays
# (``src`` its point, ``ball`` its ball, ``m`` its multiplicity). The reductions below
# add into local float64 accumulators and into ``out`` once at the end: numba cannot
# tell ``out`` from the inputs, and accumulating into it directly keeps the loops from
# vectorising (about 2x slower).

@numba.njit(**_JIT)
def _gather_stats(p, q, src, ball, m, out):
    """out[0] += sum m x, out[1] += sum m x^2 over the rows x = p[src[r]] - q[ball[r]]."""
    total, squares = np.zeros(p.shape[1]), np.zeros(p.shape[1])
    for r in range(src.shape[0]):
        row, g, mult = src[r], ball[r], np.float64(m[r])
        for c in range(p.shape[1]):
            v = np.float64(p[row, c] - q[g, c])
            total[c] += mult * v
            squares[c] += mult * v * v
    out[0] += total
    out[1] += squares


@numba.njit(**_JIT)
def _col_stats(x, m, out):
    """out[0] += m-weighted column sums, out[1] += m-weighted column sums of squares of x."""
    total, squares = np.zeros(x.shape[1]), np.zeros(x.shape[1])
    for i in range(x.shape[0]):
        mult = np.float64(m[i])
        for c in range(x.shape[1]):
            v = np.float64(x[i, c])
            total[c] += mult * v
            squares[c] += mult * v * v
    out[0] += total
    out[1] += squares


@numba.njit(**_JIT)
def _gather_norm_relu(p, q, src, ball, a, b, out):
    """out[r] = relu(a * (p[src[r]] - q[ball[r]]) + b)."""
    for r in range(src.shape[0]):
        row, g = src[r], ball[r]
        for c in range(p.shape[1]):
            v = a[c] * (p[row, c] - q[g, c]) + b[c]
            out[r, c] = v if v > 0 else 0.0


@numba.njit(**_JIT)
def _norm_relu(x, a, b, out):
    """out = relu(a * x + b)."""
    for i in range(x.shape[0]):
        for c in range(x.shape[1]):
            v = a[c] * x[i, c] + b[c]
            out[i, c] = v if v > 0 else 0.0


# The two pooling kernels keep each ball's running extremes in local arrays and write
# them once per ball (a comparison against ``out`` itself would not vectorise).

@numba.njit(**_JIT)
def _norm_max(x, off, a, b, out, arg):
    """out[g] = max over the rows r of ball g of (a * x[r] + b) per channel, arg[g] = r -
    off[g] (first maximum)."""
    g_total, w = out.shape
    best = np.empty(w, out.dtype)
    where = np.zeros(w, np.int32)
    for g in range(g_total):
        start = off[g]
        for c in range(w):
            best[c] = a[c] * x[start, c] + b[c]
            where[c] = 0
        for r in range(start + 1, off[g + 1]):
            j = np.int32(r - start)
            for c in range(w):
                v = a[c] * x[r, c] + b[c]
                if v > best[c]:
                    best[c] = v
                    where[c] = j
        for c in range(w):
            out[g, c] = best[c]
            arg[g, c] = where[c]


@numba.njit(**_JIT)
def _stats_select(x, off, m, positive, sums, sel, arg):
    """m-weighted column sums / sums of squares of x into ``sums``; per ball g and
    channel c the max (``positive[c]``) or min of x over the ball's rows into ``sel`` and
    its position in the ball in ``arg`` (first extreme)."""
    g_total, w = sel.shape
    total, squares = np.zeros(w), np.zeros(w)
    sign = np.where(positive, 1.0, -1.0).astype(x.dtype)  # the min is -max(-x)
    best = np.empty(w, x.dtype)
    where = np.zeros(w, np.int32)
    for g in range(g_total):
        start = off[g]
        for c in range(w):
            best[c] = sign[c] * x[start, c]
            where[c] = 0
        for r in range(start, off[g + 1]):
            mult = np.float64(m[r])
            j = np.int32(r - start)
            for c in range(w):
                v = x[r, c]
                total[c] += mult * v
                squares[c] += mult * np.float64(v) * v
                t = sign[c] * v
                if t > best[c]:
                    best[c] = t
                    where[c] = j
        for c in range(w):
            sel[g, c] = sign[c] * best[c]
            arg[g, c] = where[c]
    sums[0] += total
    sums[1] += squares


@numba.njit(**_JIT)
def _sparse_terms(dout, arg, off, z, scaled_w, sparse, dz):
    """The sparse dy of the pooled layer: ``sparse[c] += dout[g, c] z[row]`` and
    ``dz[row] += dout[g, c] scaled_w[c]`` with row = off[g] + arg[g, c]."""
    g_total, w = dout.shape
    for g in range(g_total):
        for c in range(w):
            d = dout[g, c]
            row = off[g] + arg[g, c]
            for i in range(z.shape[1]):
                sparse[c, i] += d * z[row, i]
                dz[row, i] += d * scaled_w[c, i]


@numba.njit(**_JIT)
def _relu_grad_sums(dz, x, a, b, dy, out):
    """dy = dz where a x + b > 0 (else 0); out[0] += sum dy, out[1] += sum dy x.

    A row's dz is the sum over its copies, so these are the padded rows' sums."""
    total, moment = np.zeros(x.shape[1]), np.zeros(x.shape[1])
    for i in range(x.shape[0]):
        for c in range(x.shape[1]):
            xv = x[i, c]
            d = dz[i, c] if a[c] * xv + b[c] > 0 else 0.0
            dy[i, c] = d
            total[c] += d
            moment[c] += np.float64(d) * xv
    out[0] += total
    out[1] += moment


@numba.njit(**_JIT)
def _gather_relu_grad_sums(dz, p, q, src, ball, a, b, dy, out):
    """As ``_relu_grad_sums`` with x = p[src] - q[ball] recomputed (first layer)."""
    total, moment = np.zeros(p.shape[1]), np.zeros(p.shape[1])
    for r in range(src.shape[0]):
        row, g = src[r], ball[r]
        for c in range(p.shape[1]):
            xv = p[row, c] - q[g, c]
            d = dz[r, c] if a[c] * xv + b[c] > 0 else 0.0
            dy[r, c] = d
            total[c] += d
            moment[c] += np.float64(d) * xv
    out[0] += total
    out[1] += moment


@numba.njit(**_JIT)
def _norm_dx(dy, x, m, coef_a, coef_b, coef_c, out):
    """BatchNorm backward summed over a row's copies: dx = A dy + m (B x + C)."""
    for i in range(x.shape[0]):
        mult = m[i]
        for c in range(x.shape[1]):
            out[i, c] = coef_a[c] * dy[i, c] + mult * (coef_b[c] * x[i, c] + coef_c[c])


@numba.njit(**_JIT)
def _gather_norm_dx_scatter(dy, p, q, src, ball, m, coef_a, coef_b, coef_c, dp, dq):
    """First layer: dx = A dy + m (B (p[src] - q[ball]) + C), then dp[src] += dx,
    dq[ball] -= dx."""
    for r in range(src.shape[0]):
        row, g, mult = src[r], ball[r], m[r]
        for c in range(p.shape[1]):
            d = coef_a[c] * dy[r, c] + mult * (coef_b[c] * (p[row, c] - q[g, c]) + coef_c[c])
            dp[row, c] += d
            dq[g, c] -= d


@dataclass
class _Layers:
    """Non-differentiable state of one call: BatchNorm buffers and settings."""

    norms: Sequence[torch.nn.BatchNorm1d]
    training: bool
    chunk_rows: int
    batch: int


@dataclass
class _Balls:
    """The distinct rows of the balls ``idx`` (G balls of k entries): ball g owns rows
    ``off[g]:off[g + 1]``; ``src`` (R,) their point rows, ``ball`` (R,) their ball,
    ``m`` (R,) their multiplicity (1 + the ball's padding copies for its first entry, 1
    otherwise); ``padded`` = G k, the row count BatchNorm averages over."""

    src: np.ndarray
    ball: np.ndarray
    m: np.ndarray
    off: np.ndarray
    padded: int

    @property
    def has_copies(self) -> bool:
        """Whether any ball was padded (some multiplicity above 1)."""
        return int(self.off[-1]) < self.padded

    @classmethod
    def of(cls, idx: torch.Tensor, dtype: torch.dtype) -> _Balls:
        """Collapse every entry equal to its ball's first entry (the ball query's
        padding) into that entry; other entries stay, in order, with multiplicity 1."""
        n_groups, k = idx.shape
        keep = torch.ones_like(idx, dtype=torch.bool)
        keep[:, 1:] = idx[:, 1:] != idx[:, :1]
        counts = keep.sum(1)
        mult = torch.ones(n_groups, k, dtype=dtype)
        mult[:, 0] = (k + 1 - counts).to(dtype)
        off = torch.zeros(n_groups + 1, dtype=torch.int64)
        torch.cumsum(counts, 0, out=off[1:])
        ball = torch.repeat_interleave(torch.arange(n_groups), counts)
        return cls(idx[keep].numpy(), ball.numpy(), mult[keep].numpy(), off.numpy(),
                   n_groups * k)

    def spans(self, chunk_rows: int) -> list[tuple[int, int]]:
        """Ball ranges of about ``chunk_rows`` rows each (at least one ball)."""
        n_groups = len(self.off) - 1
        starts = np.unique(np.searchsorted(self.off, np.arange(0, self.off[-1], chunk_rows),
                                           side="right") - 1).tolist()
        return list(zip(starts, [*starts[1:], n_groups], strict=True))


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
        mean = sums[0] / rows
        var = np.maximum(sums[1] / rows - mean * mean, 0.0)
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


_buffers = threading.local()


def _scratch(slot: int, shape: tuple[int, int], dtype: type) -> np.ndarray:
    """An uninitialised array of ``shape`` in this thread's buffer ``slot``, reused from
    call to call: the backward pass's per-row gradients are 100+ MB for the large balls,
    and a fresh array of that size is new memory whose first touch (a page fault per
    4 KB) cost about as much as the pass writing it. A buffer holds the largest size
    asked of it; a slot's previous contents are invalid after the call."""
    size = shape[0] * shape[1]
    store = getattr(_buffers, "arrays", None)
    if store is None:
        store = _buffers.arrays = {}
    buf = store.get((slot, np.dtype(dtype)))
    if buf is None or buf.size < size:
        buf = store[slot, np.dtype(dtype)] = np.empty(size, dtype)
    return buf[:size].reshape(shape)


def _each(lo: int, hi: int, off: np.ndarray, fn: Callable[[int, int, int], None]) -> None:
    """``fn(part, a, b)`` over contiguous sub-ranges of [lo, hi), one per kernel thread,
    run concurrently (the numba kernels release the GIL); inline for one thread.
    ``off`` (hi + 1 or more,) are the row offsets of the items: the sub-ranges hold
    about equal rows."""
    parts = max(1, min(kernel_threads(), hi - lo))
    if parts == 1:
        fn(0, lo, hi)
        return
    edges = (np.searchsorted(off[lo:hi + 1], np.linspace(off[lo], off[hi], parts + 1)) + lo)
    edges[0], edges[-1] = lo, hi
    run_parts(fn, edges.tolist())


def _sum_each(lo: int, hi: int, off: np.ndarray, shape: tuple[int, ...], dtype: type,
              fn: Callable[[int, int, np.ndarray], None]) -> np.ndarray:
    """:func:`_each` for reductions: ``fn(a, b, acc)`` adds into a zeroed accumulator of
    its own; returns their float64 sum."""
    accs = [np.zeros(shape, dtype) for _ in range(max(1, min(kernel_threads(), hi - lo)))]
    _each(lo, hi, off, lambda i, a, b: fn(a, b, accs[i]))
    return np.sum(accs, axis=0, dtype=np.float64)


class _Rows:
    """The distinct ball rows of one call: the gather tables and the stored pre-norm
    layers, and how to recompute a layer's ReLU output or mask for a chunk of balls
    g0:g1, whose rows are ``off[g] - off[g0] + j`` in the chunk arrays."""

    def __init__(self, p: np.ndarray, q: np.ndarray, balls: _Balls, stored: list,
                 affines: list) -> None:
        self.p, self.q, self.balls, self.stored, self.affines = p, q, balls, stored, affines
        self.off = balls.off

    def _ab(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        return tuple(v.astype(self.p.dtype) for v in self.affines[j][:2])

    def span(self, a: int, b: int) -> slice:
        """Rows of balls a:b in the arrays of all rows."""
        return slice(self.off[a], self.off[b])

    def rows(self, g0: int, a: int, b: int) -> slice:
        """Rows of balls a:b in the arrays of the chunk that starts at ball g0."""
        return slice(self.off[a] - self.off[g0], self.off[b] - self.off[g0])

    def local_off(self, a: int, b: int) -> np.ndarray:
        """Offsets of balls a:b relative to ball a's first row."""
        return self.off[a:b + 1] - self.off[a]

    def each(self, g0: int, g1: int, fn: Callable[[int, int, int], None]) -> None:
        """:func:`_each` over balls g0:g1, balanced by rows."""
        _each(g0, g1, self.off, fn)

    def sum_each(self, g0: int, g1: int, shape: tuple[int, ...], dtype: type,
                 fn: Callable[[int, int, np.ndarray], None]) -> np.ndarray:
        """:func:`_sum_each` over balls g0:g1, balanced by rows."""
        return _sum_each(g0, g1, self.off, shape, dtype, fn)

    def relu(self, j: int, g0: int, g1: int, out: np.ndarray) -> None:
        """out = relu(BN_j(x_j)) for balls g0:g1 (x_0 = p[src] - q[ball] is re-gathered)."""
        scale, shift = self._ab(j)
        balls = self.balls

        def part(_i, a, b):
            rows = self.span(a, b)
            if j == 0:
                _gather_norm_relu(self.p, self.q, balls.src[rows], balls.ball[rows], scale,
                                  shift, out[self.rows(g0, a, b)])
            else:
                _norm_relu(self.stored[j - 1][rows], scale, shift, out[self.rows(g0, a, b)])
        self.each(g0, g1, part)

    def mask(self, j: int, g0: int, g1: int, dz: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """dy = dz through layer j's ReLU for balls g0:g1; returns (sum dy, sum dy x_j)."""
        scale, shift = self._ab(j)
        balls = self.balls

        def part(a, b, acc):
            rows, local = self.span(a, b), self.rows(g0, a, b)
            if j == 0:
                _gather_relu_grad_sums(dz[local], self.p, self.q, balls.src[rows],
                                       balls.ball[rows], scale, shift, dy[local], acc)
            else:
                _relu_grad_sums(dz[local], self.stored[j - 1][rows], scale, shift,
                                dy[local], acc)
        return self.sum_each(g0, g1, (2, dz.shape[1]), np.float64, part)


class _FusedGroupedMLP(torch.autograd.Function):
    """Layers 0..L-1; ``weights[j]`` maps layer j's ReLU output z_j to x_{j+1}.

    Forward keeps x_1..x_{L-2} (pre-norm) and, of the last layer, only the selected
    extreme per ball and channel (max where gamma >= 0, min otherwise: BatchNorm is
    monotone per channel) and its position. Backward of the last layer needs no x_{L-1}:
    with dy sparse (dout at the selected rows), ``dx = A dy + m (B x + C)`` summed over
    copies and ``x = z W^T`` give ``dW = diag(B) W (z^T M z) + C (1^T M z) + diag(A)
    S^T z`` and ``dz = M (z (W^T diag(B) W) + 1 (C W)) + (A S) W`` (M = diag(m)) -- two
    small GEMMs and sparse terms. Numba kernels run on ``torch.get_num_threads()``
    threads, each on its own balls.
    """

    @staticmethod
    def forward(ctx, p, q, balls: _Balls, layers: _Layers, *params):  # noqa: D102
        n_layers = len(layers.norms)
        weights = [w.detach() for w in params[:n_layers - 1]]
        n_groups = len(balls.off) - 1
        rows = balls.padded
        if layers.training and rows < 2:
            raise ValueError(f"BatchNorm needs more than 1 value per channel when training, "
                             f"got {rows} ball rows")
        state = _Rows(p.detach().numpy(), q.detach().numpy(), balls, [], [])
        dtype = state.p.dtype
        distinct = int(balls.off[-1])
        spans = balls.spans(layers.chunk_rows)
        sums = np.zeros((2, state.p.shape[1]))
        if layers.training:
            sums = state.sum_each(0, n_groups, sums.shape, np.float64, lambda a, b, acc: (
                _gather_stats(state.p, state.q, balls.src[state.span(a, b)],
                              balls.ball[state.span(a, b)], balls.m[state.span(a, b)], acc)))
        state.affines.append(_affine(sums, rows, layers.norms[0], layers.training))
        stored: list[torch.Tensor] = []
        positive = layers.norms[-1].weight.detach().numpy() >= 0
        for j, weight in enumerate(weights):
            last = j == n_layers - 2
            width = weight.shape[0]
            sums = np.zeros((2, width))
            if last:
                sel = np.empty((n_groups, width), dtype)
                arg = np.empty((n_groups, width), np.int32)
            else:
                out = torch.empty(distinct, width, dtype=p.dtype)
            for g0, g1 in spans:
                z = np.empty((balls.off[g1] - balls.off[g0], weight.shape[1]), dtype)
                state.relu(j, g0, g1, z)
                if last:
                    x = torch.mm(torch.from_numpy(z), weight.t()).numpy()

                    def part(a, b, acc, x=x, g0=g0, sel=sel, arg=arg):
                        _stats_select(x[state.rows(g0, a, b)], state.local_off(a, b),
                                      balls.m[state.span(a, b)], positive, acc, sel[a:b],
                                      arg[a:b])
                else:
                    x = out[state.span(g0, g1)]
                    torch.mm(torch.from_numpy(z), weight.t(), out=x)
                    x = x.numpy()

                    def part(a, b, acc, x=x, g0=g0):
                        _col_stats(x[state.rows(g0, a, b)], balls.m[state.span(a, b)], acc)
                sums += state.sum_each(g0, g1, (2, width), np.float64, part)
            state.affines.append(_affine(sums, rows, layers.norms[j + 1], layers.training))
            if not last:
                stored.append(out)
                state.stored.append(out.numpy())
        a, b = state.affines[-1][:2]
        pooled = (sel * a + b).astype(dtype)
        ctx.layers, ctx.affines, ctx.balls = layers, state.affines, balls
        ctx.save_for_backward(p, q, torch.from_numpy(sel), torch.from_numpy(arg), *params,
                              *stored)
        return torch.from_numpy(pooled)

    @staticmethod
    def backward(ctx, dout):  # noqa: D102
        layers, affines, balls = ctx.layers, ctx.affines, ctx.balls
        n_layers = len(layers.norms)
        p, q, sel, arg, *rest = ctx.saved_tensors
        weights = [w.detach() for w in rest[:n_layers - 1]]
        gammas = rest[n_layers - 1:2 * n_layers - 1]
        state = _Rows(p.detach().numpy(), q.detach().numpy(), balls,
                      [x.numpy() for x in rest[3 * n_layers - 1:]], affines)
        dtype = state.p.dtype
        n_groups, rows, off = len(balls.off) - 1, balls.padded, balls.off
        distinct = int(off[-1])
        spans = balls.spans(layers.chunk_rows)
        dout = dout.contiguous().numpy()
        sel, arg = sel.numpy(), arg.numpy()
        mult = torch.from_numpy(balls.m)
        dweights, dgammas, dbetas = [None] * (n_layers - 1), [None] * n_layers, [None] * n_layers

        def coefs(j, sums):
            """(A, B, C) of ``dx = A dy + m (B x + C)`` of layer j; records its dgamma,
            dbeta."""
            _, _, mean, invstd = affines[j]
            dxhat = invstd * (sums[1] - mean * sums[0])
            coef_a = gammas[j].detach().double().numpy() * invstd
            if layers.training:  # batch statistics depend on x too
                coef_b = -coef_a * invstd * dxhat / rows
                coef_c = -coef_a * sums[0] / rows - coef_b * mean
            else:
                coef_b = coef_c = np.zeros_like(coef_a)
            dgammas[j] = torch.from_numpy(dxhat).to(p.dtype)
            dbetas[j] = torch.from_numpy(sums[0]).to(p.dtype)
            return coef_a, coef_b, coef_c

        # last layer: sparse dy, no stored x
        coef_a, coef_b, coef_c = coefs(n_layers - 1, np.stack(
            [dout.sum(0, dtype=np.float64), (dout * sel).sum(0, dtype=np.float64)]))
        w64 = weights[-1].double()
        mix = ((w64.t() * torch.from_numpy(coef_b)) @ w64).to(p.dtype)  # W^T diag(B) W
        shift = (torch.from_numpy(coef_c) @ w64).to(p.dtype)
        scaled_w = (w64 * torch.from_numpy(coef_a).unsqueeze(1)).numpy().astype(dtype)
        width = w64.shape[1]
        gram = torch.zeros(width, width, dtype=torch.float64)
        colsum = torch.zeros(width, dtype=torch.float64)
        sparse = np.zeros(w64.shape)
        dy_slot = 0
        dy = _scratch(dy_slot, (distinct, width), dtype)
        sums = np.zeros((2, width))
        for g0, g1 in spans:
            chunk = state.span(g0, g1)
            z = np.empty((chunk.stop - chunk.start, width), dtype)
            state.relu(n_layers - 2, g0, g1, z)
            zt = torch.from_numpy(z)
            # M z: a row stands for its copies (skipped when no ball has any)
            zm = zt * mult[chunk].unsqueeze(1) if balls.has_copies else zt
            gram += (zm.t() @ zt).double()
            colsum += zm.sum(0).double()
            dz = torch.mm(zm, mix)
            if balls.has_copies:
                dz.addr_(mult[chunk], shift)
            else:
                dz += shift
            dz = dz.numpy()

            def part(a, b, acc, z=z, dz=dz, g0=g0):
                local = state.rows(g0, a, b)
                _sparse_terms(dout[a:b], arg[a:b], state.local_off(a, b), z[local], scaled_w,
                              acc, dz[local])
            sparse += state.sum_each(g0, g1, sparse.shape, dtype, part)
            sums += state.mask(n_layers - 2, g0, g1, dz, dy[chunk])
        dweights[-1] = ((w64 * torch.from_numpy(coef_b).unsqueeze(1)) @ gram
                        + torch.outer(torch.from_numpy(coef_c), colsum)
                        + torch.from_numpy(sparse) * torch.from_numpy(coef_a).unsqueeze(1)
                        ).to(p.dtype)
        # middle layers: dense BatchNorm backward from the stored x_j
        for j in range(n_layers - 2, 0, -1):
            cur = tuple(v.astype(dtype) for v in coefs(j, sums))
            weight = weights[j - 1]
            dy_slot = 1 - dy_slot  # dy is read while dy_prev is written
            dy_prev = _scratch(dy_slot, (distinct, weight.shape[1]), dtype)
            sums = np.zeros((2, weight.shape[1]))
            dweight = torch.zeros_like(weight)
            x_j = state.stored[j - 1]
            for g0, g1 in spans:
                chunk = state.span(g0, g1)
                dx = np.empty((chunk.stop - chunk.start, weight.shape[0]), dtype)

                def part(_i, a, b, dx=dx, g0=g0, cur=cur, dy=dy, x_j=x_j):
                    rows_ab = state.span(a, b)
                    _norm_dx(dy[rows_ab], x_j[rows_ab], balls.m[rows_ab], *cur,
                             dx[state.rows(g0, a, b)])
                state.each(g0, g1, part)
                z = np.empty((chunk.stop - chunk.start, weight.shape[1]), dtype)
                state.relu(j - 1, g0, g1, z)
                dx_t = torch.from_numpy(dx)
                dweight.addmm_(dx_t.t(), torch.from_numpy(z))
                sums += state.mask(j - 1, g0, g1, torch.mm(dx_t, weight).numpy(), dy_prev[chunk])
            dweights[j - 1] = dweight
            dy = dy_prev
        # first layer: scatter into the gather tables; threads split the clouds, whose
        # rows of p are disjoint
        cur = tuple(v.astype(dtype) for v in coefs(0, sums))
        dp = np.zeros(state.p.shape, dtype)
        dq = np.zeros(state.q.shape, dtype)
        per = n_groups // layers.batch

        def scatter(_i, b0, b1):
            rows_ab = state.span(b0 * per, b1 * per)
            _gather_norm_dx_scatter(dy[rows_ab], state.p, state.q, balls.src[rows_ab],
                                    balls.ball[rows_ab], balls.m[rows_ab], *cur, dp, dq)
        _each(0, layers.batch, off[::per], scatter)
        return (torch.from_numpy(dp), torch.from_numpy(dq), None, None, *dweights, *dgammas,
                *dbetas)


def _predict(p: torch.Tensor, q: torch.Tensor, balls: _Balls, layers: _Layers,
             weights: Sequence[torch.Tensor]) -> torch.Tensor:
    """Running-statistics forward, depth first per chunk: nothing of size (rows, w) kept."""
    pn, qn = p.detach().numpy(), q.detach().numpy()
    state = _Rows(pn, qn, balls, [], [])
    dtype = pn.dtype
    n_groups = len(balls.off) - 1
    affines = [tuple(v.astype(dtype) for v in _affine(None, 0, norm, False)[:2])
               for norm in layers.norms]
    pooled = np.empty((n_groups, weights[-1].shape[0]), dtype)
    arg = np.empty(pooled.shape, np.int32)
    for g0, g1 in balls.spans(layers.chunk_rows):
        z = np.empty((balls.off[g1] - balls.off[g0], pn.shape[1]), dtype)

        def first(_i, a, b, z=z, g0=g0):
            rows = state.span(a, b)
            _gather_norm_relu(pn, qn, balls.src[rows], balls.ball[rows], *affines[0],
                              z[state.rows(g0, a, b)])
        state.each(g0, g1, first)
        for li, weight in enumerate(weights, start=1):
            x = torch.mm(torch.from_numpy(z), weight.detach().t()).numpy()
            if li < len(weights):
                z = np.empty_like(x)

                def middle(_i, a, b, x=x, z=z, g0=g0, li=li):
                    rows = state.rows(g0, a, b)
                    _norm_relu(x[rows], *affines[li], z[rows])
                state.each(g0, g1, middle)

        def pool(_i, a, b, x=x, g0=g0):
            _norm_max(x[state.rows(g0, a, b)], state.local_off(a, b), *affines[-1],
                      pooled[a:b], arg[a:b])
        state.each(g0, g1, pool)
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
        Ball members (validated indices into N). Entries equal to their ball's first
        entry (the ball query's padding) are computed once, with a multiplicity; the
        result is the same for any ``idx``.
    linears : sequence of Linear
        Layers 2..L (no bias), L >= 2.
    norms : sequence of BatchNorm1d
        Layers 1..L; their running statistics are updated when ``training``.
    training : bool
        Batch statistics (and running-statistics update) or running statistics.
    chunk_rows : int, default=CHUNK_ROWS
        Distinct ball rows per processing chunk (whole balls, at least one).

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
    layers = _Layers(norms=list(norms), training=training, chunk_rows=chunk_rows, batch=b)
    p = first.reshape(b * n, -1).contiguous()
    q = centre_term.reshape(b * s, -1).contiguous()
    weights = [lin.weight for lin in linears]
    params = weights + [nm.weight for nm in norms] + [nm.bias for nm in norms]
    balls = _Balls.of(src, first.dtype)
    if not training and not (torch.is_grad_enabled() and any(
            t.requires_grad for t in (p, q, *params))):
        return _predict(p, q, balls, layers, weights).view(b, s, -1)
    return _FusedGroupedMLP.apply(p, q, balls, layers, *params).view(b, s, -1)
