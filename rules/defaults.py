"""Default parameters of :mod:`rules`, as plain values.

Importing this module loads nothing heavy (no mlxtend, pandas or scikit-learn), so a
command line can show the defaults in its help text.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["DEFAULT_DELTA", "DEFAULT_MAX_LEN", "DEFAULT_MIN_CONFIDENCE", "DEFAULT_MIN_FRACTION",
           "DEFAULT_MIN_LIFT", "DEFAULT_MIN_POINTS", "DEFAULT_MIN_SUPPORT",
           "DEFAULT_OCCURRENCE_THRESHOLD", "MINER_DEFAULTS"]

DEFAULT_MIN_SUPPORT = 0.05
DEFAULT_MIN_CONFIDENCE = 0.5
#: Rules need lift > 1: an antecedent independent of the scene carries no evidence.
DEFAULT_MIN_LIFT = 1.0
#: Default maximum number of elements in an antecedent.
DEFAULT_MAX_LEN = 3
#: Default presence thresholds: 50 points, or 0.5 % of the scene's labeled points.
DEFAULT_MIN_POINTS = 50
DEFAULT_MIN_FRACTION = 0.005
#: Occurrence threshold of [Dual-task] step (i): keep elements with P(present | scene) > 0.85.
DEFAULT_OCCURRENCE_THRESHOLD = 0.85
#: Default scene-similarity threshold δ ([Dual-task] leaves the value open).
DEFAULT_DELTA = 0.1

#: :class:`rules.RuleMiner`'s parameters and their defaults, in its order.
MINER_DEFAULTS = MappingProxyType({
    "min_support": DEFAULT_MIN_SUPPORT, "min_confidence": DEFAULT_MIN_CONFIDENCE,
    "min_lift": DEFAULT_MIN_LIFT, "presence_min_points": DEFAULT_MIN_POINTS,
    "presence_min_fraction": DEFAULT_MIN_FRACTION,
    "occurrence_threshold": DEFAULT_OCCURRENCE_THRESHOLD, "max_len": DEFAULT_MAX_LEN,
    "algorithm": "fpgrowth", "prune_redundant": True,
})
