"""What every benchmark script shares: the process's peak resident memory."""

from __future__ import annotations

import resource
import sys


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, in MiB (``getrusage``).

    The kernel keeps the maximum, so in one process the figure only grows; scripts that
    need one figure per configuration measure each in a fresh subprocess.
    """
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 2**20 if sys.platform == "darwin" else rss / 1024  # bytes on macOS, KiB on Linux
