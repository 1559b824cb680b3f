"""The shared option checks of :mod:`hybrid.config`."""

from __future__ import annotations

import numbers

import pytest

from hybrid.config import check_choice, check_number
from hybrid.errors import InputError


def test_check_choice_returns_the_value_and_lists_the_options():
    assert check_choice("cosine", "lr_schedule", ("step", "cosine")) == "cosine"
    assert check_choice("b", "mode", iter("abc")) == "b"  # any iterable of options
    with pytest.raises(InputError, match=r"^lr_schedule must be one of step, cosine, "
                                         r"got 'linear'$"):
        check_choice("linear", "lr_schedule", ("step", "cosine"))
    with pytest.raises(ValueError, match="mode must be one of a, b, got 3"):
        check_choice(3, "mode", ("a", "b"))


def test_check_number_gives_python_numbers_and_refuses_bools():
    value = check_number(4, "votes", numbers.Integral, min_val=1)
    assert value == 4 and type(value) is int
    assert type(check_number(2, "lam", numbers.Real, min_val=0)) is float
    with pytest.raises(ValueError, match="votes == 0, must be >= 1"):
        check_number(0, "votes", numbers.Integral, min_val=1)
    with pytest.raises(TypeError, match="votes must be an instance of int, not bool"):
        check_number(True, "votes", numbers.Integral, min_val=1)
