"""Suite-wide settings and fixtures. `make test` and CI run the same profile: property
tests draw fresh random examples on every run (a failure prints the blob that reproduces it
with ``@reproduce_failure``). ``HYPOTHESIS_PROFILE=derandomized`` draws the same examples
every time, for bisecting."""

import ast
import os
import subprocess
import sys
from collections.abc import Callable, Iterable

import pytest
from hypothesis import settings

settings.register_profile("default", deadline=None, print_blob=True)
settings.register_profile("derandomized", deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture
def modules_loaded_by() -> Callable[[str, Iterable[str]], list[str]]:
    """``run(code, modules)``: runs ``code`` in a fresh interpreter and returns, sorted,
    which of ``modules`` (dotted names) it left loaded; the code must exit normally."""

    def run(code: str, modules: Iterable[str]) -> list[str]:
        probe = f"\nimport sys\nprint(sorted(m for m in {sorted(modules)!r} if m in sys.modules))"
        done = subprocess.run([sys.executable, "-c", code + probe], capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return ast.literal_eval(done.stdout.strip().splitlines()[-1])

    return run
