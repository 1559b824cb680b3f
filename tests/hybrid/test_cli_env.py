"""The ``hybrid`` command's OpenMP wait policy default."""

import os
import subprocess
import sys

CODE = "import os, hybrid.cli; print(os.environ['OMP_WAIT_POLICY'])"


def _policy(env: dict) -> str:
    done = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_passive_unless_the_environment_says_otherwise():
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    assert _policy(env) == "PASSIVE"
    assert _policy({**env, "OMP_WAIT_POLICY": "ACTIVE"}) == "ACTIVE"
