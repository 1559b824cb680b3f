"""The mrf package stands alone."""

from __future__ import annotations


def test_no_torch_or_hybrid_imports(modules_loaded_by):
    assert modules_loaded_by("import mrf", ("torch", "hybrid")) == []
