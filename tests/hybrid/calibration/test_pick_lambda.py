"""Choosing a lambda: the best validation mIoU, unless it gains less than min_gain over
the MRF switched off."""

from types import SimpleNamespace

import pytest

from hybrid.calibration import Calibrator
from hybrid.calibration.fit import pick_lambda


def _off(lam):
    return lam == 0


def test_a_gain_below_min_gain_keeps_the_mrf_off():
    scores = {0.0: SimpleNamespace(miou=0.5483, oacc=0.8317),
              0.05: SimpleNamespace(miou=0.5488, oacc=0.8315),
              0.5: SimpleNamespace(miou=0.52, oacc=0.82)}
    grid = [0.0, 0.05, 0.5]
    assert pick_lambda(grid, scores, _off, 0.005) == 0.0
    assert pick_lambda(grid, scores, _off, 0.0) == 0.05  # min_gain 0: the best
    scores[0.05] = SimpleNamespace(miou=0.5533, oacc=0.83)  # +0.005: kept
    assert pick_lambda(grid, scores, _off, 0.005) == 0.05


def test_ties_go_to_oacc_then_to_the_earlier_entry():
    scores = {0.0: SimpleNamespace(miou=0.5, oacc=0.8), 0.1: SimpleNamespace(miou=0.6, oacc=0.8),
              0.2: SimpleNamespace(miou=0.6, oacc=0.9), 0.3: SimpleNamespace(miou=0.6, oacc=0.9)}
    assert pick_lambda([0.0, 0.1, 0.2, 0.3], scores, _off, 0.005) == 0.2
    # several entries off (every eta and weighting at lambda 0): the best of them
    keys = [("a", 0.0), ("b", 0.0), ("a", 0.5)]
    tuples = {("a", 0.0): SimpleNamespace(miou=0.50, oacc=0.8),
              ("b", 0.0): SimpleNamespace(miou=0.51, oacc=0.8),
              ("a", 0.5): SimpleNamespace(miou=0.512, oacc=0.9)}
    assert pick_lambda(keys, tuples, lambda k: k[1] == 0, 0.005) == ("b", 0.0)
    # no entry off in the grid: the best, whatever its gain
    assert pick_lambda([("a", 0.5)], tuples, lambda k: k[1] == 0, 0.5) == ("a", 0.5)


@pytest.mark.parametrize(("value", "error"), [(-0.1, ValueError), (1.5, ValueError),
                                              ("0.1", TypeError)])
def test_min_gain_is_checked(value, error):
    with pytest.raises(error, match="min_gain"):
        Calibrator(min_gain=value)._validate_params()
