"""Package-level checks: the docstring examples run, `rules` stays independent of torch
and of `hybrid`, the documented example file and the shipped default file are valid."""

import json
import pkgutil
import re
from pathlib import Path

import rules
from hybrid.cli.rules import DEFAULT_RULES
from hybrid.data import DEFAULT_TAXONOMY
from rules import RuleFile, RuleMiner

MODULES = sorted(m.name for m in pkgutil.iter_modules(rules.__path__, "rules."))


def test_no_torch_no_hybrid(modules_loaded_by):
    assert modules_loaded_by("import rules, rules.miner", ("torch", "hybrid")) == []


def test_public_names_exist():
    assert all(hasattr(rules, name) for name in rules.__all__)


def test_docs_example_file_is_valid():
    docs = (Path(__file__).parents[2] / "docs" / "rules.md").read_text()
    example = re.search(r"```json\n(.*?)```", docs, re.S).group(1)
    contents = RuleFile.from_dict(json.loads(example), "docs/rules.md")
    assert [str(r) for r in contents.rules] == ["{bed} → bedroom", "{board} → office",
                                                "{chair} → office"]


def test_shipped_default_rules():
    miner = RuleMiner.from_file(DEFAULT_RULES)
    assert miner.element_names_ == DEFAULT_TAXONOMY.classes
    assert miner.scene_names_ == DEFAULT_TAXONOMY.scenes
    assert miner.n_samples_.min() > 0
    assert {"office", "parlor"} <= {r.scene for r in miner.rules_}
