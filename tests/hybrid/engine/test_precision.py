import pytest
import torch

from hybrid.engine.precision import MATMUL_PRECISIONS, check_matmul_precision, matmul_precision
from hybrid.errors import InputError


def test_scoped_and_restored_even_on_error():
    before = torch.get_float32_matmul_precision()
    for value in MATMUL_PRECISIONS:
        with matmul_precision(value):
            assert torch.get_float32_matmul_precision() == value
        assert torch.get_float32_matmul_precision() == before
    with pytest.raises(RuntimeError, match="boom"), matmul_precision("medium"):
        raise RuntimeError("boom")
    assert torch.get_float32_matmul_precision() == before


def test_medium_rounds_products_only_as_bfloat16_would():
    g = torch.Generator().manual_seed(0)
    a, b = torch.randn(64, 256, generator=g), torch.randn(256, 32, generator=g)
    exact = a.double() @ b.double()
    with matmul_precision("highest"):
        high = a @ b
    with matmul_precision("medium"):
        medium = a @ b
    assert medium.dtype == torch.float32
    assert (high.double() - exact).abs().max() < 1e-3
    # at worst the error of bfloat16 operands (8-bit mantissa) with float32 accumulation
    bf16 = a.bfloat16().double() @ b.bfloat16().double()
    bound = (a.abs().double() @ b.abs().double()) * 2 ** -7
    assert ((medium.double() - exact).abs() <= bound + 1e-4).all()
    assert (bf16 - exact).abs().max() > 1e-3  # the check above is not vacuous


def test_rejects_unknown_values():
    assert check_matmul_precision("high") == "high"
    with pytest.raises(InputError, match="matmul_precision must be one of highest, high, "
                                         "medium, got 'bf16'"):
        check_matmul_precision("bf16")
    with pytest.raises(InputError), matmul_precision("low"):
        pass
