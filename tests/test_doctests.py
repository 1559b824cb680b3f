"""Every docstring example of the five packages runs and holds: one
``pytest --doctest-modules`` over hybrid, segmentation, mrf, rules and estimator_base."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hybrid", "segmentation", "mrf", "rules", "estimator_base")

#: Examples that must exist (and pass), one per package at least.
REQUIRED = ("hybrid/metrics.py::hybrid.metrics.confusion_matrix",
            "hybrid/data/io.py::hybrid.data.io", "hybrid/engine/config.py::hybrid.engine.config",
            "hybrid/engine/trainer.py::hybrid.engine.trainer.Trainer",
            "segmentation/estimator.py::segmentation.estimator.RegionGrowing",
            "mrf/voxel.py::mrf.voxel.VoxelMRF", "rules/miner.py::rules.miner.RuleMiner",
            "estimator_base/__init__.py::estimator_base.check_param")


def test_doctest_modules():
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--doctest-modules", "-p", "no:cacheprovider",
         "-p", "no:xdist", "-v", *PACKAGES],
        cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    passed = [line.split()[0] for line in done.stdout.splitlines() if " PASSED" in line]
    missing = [name for name in REQUIRED if not any(p.startswith(name) for p in passed)]
    assert not missing, missing
