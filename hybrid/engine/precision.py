"""Float32 matrix-multiplication precision, scoped to a block.

``"highest"`` multiplies in float32 (torch's default). ``"medium"`` lets torch round the
operands of float32 matrix products to bfloat16 and accumulate in float32 where the
hardware has a fast path: on CPUs with AMX or AVX-512 BF16 (oneDNN) the PointNet++ GEMMs
run 2-5x faster; elsewhere it computes as ``"high"``. ``"high"`` allows TF32 on CUDA
(on CPUs without TF32 it is float32). Only matrix products change; element-wise work,
BatchNorm statistics, reductions and stored activations stay float32. It is torch's own
switch (:func:`torch.set_float32_matmul_precision`), restored when the block ends.

>>> import torch
>>> from hybrid.engine.precision import matmul_precision
>>> with matmul_precision("medium"):
...     torch.get_float32_matmul_precision()
'medium'
>>> torch.get_float32_matmul_precision()
'highest'
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from hybrid.config import check_choice

__all__ = ["MATMUL_PRECISIONS", "check_matmul_precision", "matmul_precision"]

#: Accepted values, most exact first.
MATMUL_PRECISIONS: tuple[str, ...] = ("highest", "high", "medium")


def check_matmul_precision(value: object, name: str = "matmul_precision") -> str:
    """``value`` if it is one of :data:`MATMUL_PRECISIONS`, else an ``InputError`` that
    calls the option ``name``."""
    return check_choice(value, name, MATMUL_PRECISIONS)


@contextmanager
def matmul_precision(value: str) -> Iterator[None]:
    """Run the block under ``torch.set_float32_matmul_precision(value)``."""
    import torch  # here, so that configs can check values without importing torch

    check_matmul_precision(value)
    before = torch.get_float32_matmul_precision()
    torch.set_float32_matmul_precision(value)
    try:
        yield
    finally:
        torch.set_float32_matmul_precision(before)
