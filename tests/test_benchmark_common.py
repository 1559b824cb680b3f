"""The helpers every benchmark script shares (``benchmarks/_common.py``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "_common.py"
_spec = importlib.util.spec_from_file_location("bench_common", _PATH)
common = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(common)


def test_steal_percent_is_the_share_of_ticks_between_two_readings():
    assert common.steal_percent((100, 1000), (130, 1200)) == pytest.approx(15.0)
    assert common.steal_percent((100, 1000), (100, 1400)) == 0.0
    # unknown, or no ticks in between: no figure rather than a made-up one
    assert common.steal_percent(None, (1, 2)) is None
    assert common.steal_percent((1, 2), None) is None
    assert common.steal_percent((5, 50), (5, 50)) is None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc/stat is Linux's")
def test_cpu_counters_read_the_kernels_totals():
    first = common.cpu_counters()
    fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    later = common.cpu_counters()
    steal, total = int(fields[8]), sum(int(v) for v in fields[1:9])
    assert first[0] <= steal <= later[0] and first[1] <= total <= later[1]
    assert 0 <= first[0] <= first[1]
