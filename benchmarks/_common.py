"""What every benchmark script shares: the process's peak resident memory, and the share
of CPU time the hypervisor gave to other guests while a run went on (steal)."""

from __future__ import annotations

import resource
import sys
from pathlib import Path


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, in MiB (``getrusage``).

    The kernel keeps the maximum, so in one process the figure only grows; scripts that
    need one figure per configuration measure each in a fresh subprocess.
    """
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 1024  # bytes on macOS, KiB on Linux


def cpu_counters() -> tuple[int, int] | None:
    """(steal, total) CPU ticks of the whole machine so far (Linux ``/proc/stat``), or
    None where the kernel does not say."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    except OSError:
        return None
    if fields[0] != "cpu" or len(fields) < 9:
        return None
    ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    return ticks[7], sum(ticks)


def steal_percent(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """Percent of the machine's CPU ticks between two :func:`cpu_counters` readings that
    the hypervisor ran other guests on while this one had work (None if unknown).

    On a shared VM this is why the same run takes 25 s one hour and 35 s the next: a
    timing taken at 20 % steal is not comparable with one taken at 0 %.
    """
    if before is None or after is None or after[1] <= before[1]:
        return None
    return 100.0 * (after[0] - before[0]) / (after[1] - before[1])
