"""The mrf package stands alone."""

from __future__ import annotations


def test_no_torch_or_hybrid_imports():
    import subprocess
    import sys

    code = ("import sys, mrf; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('torch', 'hybrid')]; print(bad); sys.exit(bool(bad))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
