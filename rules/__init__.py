"""Scene-element association rules ([Dual-task] §3.3): occurrence statistics, the
human-reviewable relationship sample, rule mining with mlxtend, scene correction with
explanations (by the rules, by the likelihood of the detected elements, or by a logistic
model of the elements' shares of the points), and versioned
rules files.

Knows nothing of torch or of :mod:`hybrid`; works on plain arrays and names. Names load
on first use, so that reading :mod:`rules.defaults` (e.g. for a command line's help)
does not load mlxtend, pandas or scikit-learn.

Examples
--------
>>> import rules
>>> counts = [[900, 0, 40], [800, 0, 0], [0, 700, 30], [0, 600, 0]]
>>> miner = rules.RuleMiner(min_support=0.2).fit(
...     counts, [0, 0, 1, 1], ["bed", "board", "chair"], ["bedroom", "office"])
>>> miner.correct([0.52, 0.48], {"board"}).scene
'office'
"""

import importlib

#: Public name -> the module of this package that defines it.
_LAZY = {
    "DEFAULT_DELTA": "defaults",
    "MINER_DEFAULTS": "defaults",
    "RULES_VERSION": "rulefile",
    "SUPPORTED_VERSIONS": "rulefile",
    "CandidateScore": "correction",
    "Correction": "correction",
    "RelationshipSample": "relationship",
    "Rule": "association",
    "RuleFile": "rulefile",
    "RuleFileError": "_validation",
    "RuleMiner": "miner",
    "SceneLikelihood": "likelihood",
    "SceneLogistic": "logistic",
    "association_rules_kwargs": "association",
    "correct": "correction",
    "detected": "likelihood",
    "load_rule_file": "rulefile",
    "log_shares": "logistic",
    "room_features": "logistic",
    "mine_rules": "association",
    "mine_scene_rules": "miner",
    "occurrence_table": "occurrence",
    "presence_matrix": "occurrence",
    "relationship_sample": "relationship",
    "scene_item": "association",
    "sort_rules": "association",
}

__all__ = list(_LAZY)


# PEP 562 lazy names: a deliberate twin of segmentation/__init__.py (the packages stand alone)
def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"rules.{_LAZY[name]}"), name)
        globals()[name] = value  # later reads skip this function
        return value
    raise AttributeError(f"module 'rules' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
