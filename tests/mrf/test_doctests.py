"""The docstring examples of the mrf package run and hold."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["mrf", "mrf.energy", "mrf.solvers", "mrf.segment_mrf", "mrf.voxel", "mrf.contrast"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, extraglobs={"np": __import__("numpy")},
                                        optionflags=doctest.NORMALIZE_WHITESPACE)
    assert attempted > 0 and failed == 0


def test_no_torch_or_hybrid_imports():
    import subprocess
    import sys

    code = ("import sys, mrf; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('torch', 'hybrid')]; print(bad); sys.exit(bool(bad))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
