"""Scene-element association rules (seed 000 §3.3): occurrence statistics, the
human-reviewable relationship sample, rule mining with mlxtend, scene correction with
explanations, and versioned rules files.

Knows nothing of torch or of :mod:`hybrid`; works on plain arrays and names.

Examples
--------
>>> import rules
>>> counts = [[900, 0, 40], [800, 0, 0], [0, 700, 30], [0, 600, 0]]
>>> miner = rules.RuleMiner(min_support=0.2).fit(
...     counts, [0, 0, 1, 1], ["bed", "board", "chair"], ["bedroom", "office"])
>>> miner.correct([0.52, 0.48], {"board"}).scene
'office'
"""

from rules._validation import RuleFileError
from rules.correction import DEFAULT_DELTA, CandidateScore, Correction, correct
from rules.miner import RuleMiner, mine_scene_rules
from rules.mining import Rule, association_rules_kwargs, mine_rules, scene_item, sort_rules
from rules.occurrence import occurrence_table, presence_matrix
from rules.relationship import RelationshipSample, relationship_sample
from rules.rulefile import RULES_VERSION, SUPPORTED_VERSIONS, RuleFile, load_rule_file

__all__ = [
    "DEFAULT_DELTA",
    "RULES_VERSION",
    "SUPPORTED_VERSIONS",
    "CandidateScore",
    "Correction",
    "RelationshipSample",
    "Rule",
    "RuleFile",
    "RuleFileError",
    "RuleMiner",
    "association_rules_kwargs",
    "correct",
    "load_rule_file",
    "mine_rules",
    "mine_scene_rules",
    "occurrence_table",
    "presence_matrix",
    "relationship_sample",
    "scene_item",
    "sort_rules",
]
