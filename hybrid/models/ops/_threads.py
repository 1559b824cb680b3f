"""The kernel threads of the CPU ops: one persistent pool per process.

Work is split into contiguous parts, one per thread of ``torch.get_num_threads()``
(so ``torch.set_num_threads(1)`` makes the ops serial); the calling thread runs the
first part, the pool the others. The parts must release the GIL to run concurrently:
numba ``nogil`` kernels, torch GEMMs and scipy ``cKDTree`` queries do. A pool is kept
rather than threads started per call because starting and joining a Python thread
costs about as much as one of the small per-cloud queries it would run (0.2-0.5 ms
each on a 2-core VM).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch

_pool: ThreadPoolExecutor | None = None
_pool_key = (0, 0)  # (pid, workers): a forked child must not reuse its parent's threads


def kernel_threads() -> int:
    """Threads the CPU ops use: torch's intra-op thread count."""
    return torch.get_num_threads()


def run_parts(fn: Callable[[int, int, int], None], edges: Sequence[int]) -> None:
    """``fn(part, edges[part], edges[part + 1])`` for every part, concurrently."""
    global _pool, _pool_key
    parts = len(edges) - 1
    if parts == 1:
        fn(0, edges[0], edges[1])
        return
    if _pool is None or _pool_key[0] != os.getpid() or _pool_key[1] < parts - 1:
        if _pool is not None and _pool_key[0] == os.getpid():
            _pool.shutdown(wait=False)
        _pool, _pool_key = ThreadPoolExecutor(parts - 1, "hybrid-ops"), (os.getpid(), parts - 1)
    futures = [_pool.submit(fn, i, edges[i], edges[i + 1]) for i in range(1, parts)]
    fn(0, edges[0], edges[1])
    for future in futures:
        future.result()


def for_each_item(n_items: int, fn: Callable[[int], None]) -> None:
    """``fn(i)`` for i in [0, n_items), the items split evenly over the kernel threads."""
    parts = max(1, min(kernel_threads(), n_items))
    edges = np.linspace(0, n_items, parts + 1).round().astype(int).tolist()

    def items(part: int, a: int, b: int) -> None:
        for i in range(a, b):
            fn(i)

    run_parts(items, edges)
