"""Scene-element association rules mined with mlxtend ([Dual-task] §3.3 (1), step iii).

Every labeled scene is a transaction: the names of the elements present in it plus one
scene item ``scene=<name>``. Frequent itemsets come from mlxtend's ``fpgrowth`` (or
``apriori``); ``association_rules`` turns them into rules, and we keep the rules whose
consequent is exactly one scene item, ``{elements} → scene``, with

- support    = fraction of transactions containing the antecedent and the scene,
- confidence = support / (fraction containing the antecedent) = P(scene | antecedent),
- lift       = confidence / (fraction of transactions of that scene),

and drop rules with lift ≤ ``min_lift`` (default 1: an antecedent that does not make
the scene likelier is no evidence for it; lift is rounded to 12 decimals first).
(No transaction holds two scene items, so an antecedent never contains one.)

mlxtend 0.23.2 added a ``num_itemsets`` argument to ``association_rules`` (the number
of transactions, needed only for data with missing values); 0.23.1 and earlier do not
accept it. :func:`association_rules_kwargs` inspects the installed signature and passes
it only where it exists (pyproject pins ``mlxtend>=0.23,<0.26``).

mlxtend and pandas load when rules are mined, not with this module: labeling reads
:class:`Rule` objects from a rules file, and importing mlxtend (with the scikit-learn
and pandas it brings) would add over a second to every ``hybrid label``.
"""

from __future__ import annotations

import inspect
import itertools
import logging
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from estimator_base import check_param
from rules._validation import (
    SCENE_ITEM_PREFIX,
    RuleFileError,
    check_bool,
    check_choice,
)
from rules.defaults import (
    DEFAULT_MAX_LEN,
    DEFAULT_MIN_CONFIDENCE,
    DEFAULT_MIN_LIFT,
    DEFAULT_MIN_SUPPORT,
)
from rules.relationship import RelationshipSample

if TYPE_CHECKING:
    import pandas as pd

log = logging.getLogger(__name__)

#: Frequent-itemset algorithms of mlxtend (functions of ``mlxtend.frequent_patterns``).
ALGORITHMS = ("fpgrowth", "apriori")

_RULE_KEYS = ("antecedent", "scene", "support", "confidence", "lift")


@dataclass(frozen=True)
class Rule:
    """One association rule ``antecedent → scene``.

    Parameters
    ----------
    antecedent : frozenset of str
        Element names (at least one).
    scene : str
        The scene the rule predicts.
    support : float in [0, 1]
        Fraction of transactions holding the antecedent and the scene.
    confidence : float in [0, 1]
        P(scene | antecedent) over the transactions.
    lift : float ≥ 0
        confidence / P(scene); > 1 means the antecedent makes the scene more likely.
    """

    antecedent: frozenset[str]
    scene: str
    support: float
    confidence: float
    lift: float

    def __post_init__(self) -> None:
        if isinstance(self.antecedent, str):
            raise ValueError(f"antecedent must be a collection of element names, got the "
                             f"string {self.antecedent!r}; wrap it in a list")
        antecedent = frozenset(self.antecedent)
        if not antecedent or any(not isinstance(e, str) or not e for e in antecedent):
            raise ValueError(f"antecedent must hold at least one element name, got "
                             f"{sorted(map(repr, antecedent))}")
        if not isinstance(self.scene, str) or not self.scene:
            raise ValueError(f"scene must be a scene name, got {self.scene!r}")
        object.__setattr__(self, "antecedent", antecedent)
        for name in ("support", "confidence"):
            object.__setattr__(self, name, check_param(getattr(self, name), name, numbers.Real,
                                                       min_val=0, max_val=1))
        object.__setattr__(self, "lift", check_param(self.lift, "lift", numbers.Real, min_val=0))

    def __str__(self) -> str:
        return f"{{{', '.join(sorted(self.antecedent))}}} → {self.scene}"

    def to_dict(self) -> dict:
        """Plain data, antecedent sorted: the rule's entry in a rules file."""
        return {"antecedent": sorted(self.antecedent), "scene": self.scene,
                "support": self.support, "confidence": self.confidence, "lift": self.lift}

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "rule") -> Rule:
        """Build a rule from :meth:`to_dict` output; raises :class:`RuleFileError`."""
        if not isinstance(data, Mapping):
            raise RuleFileError(f"{where}: expected a mapping with keys {', '.join(_RULE_KEYS)}, "
                                f"got {data!r}")
        missing = [k for k in _RULE_KEYS if k not in data]
        unknown = sorted(set(data) - set(_RULE_KEYS))
        if missing or unknown:
            raise RuleFileError(f"{where}: missing key(s) {missing}, unknown key(s) {unknown}; "
                                f"a rule has exactly {', '.join(_RULE_KEYS)}")
        try:
            return cls(**{k: data[k] for k in _RULE_KEYS})
        except (TypeError, ValueError) as exc:
            raise RuleFileError(f"{where}: {exc}") from None


def scene_item(scene: str) -> str:
    """The transaction item of a scene: ``"scene=<name>"``."""
    return f"{SCENE_ITEM_PREFIX}{scene}"


def association_rules_kwargs(func: Callable, n_transactions: int) -> dict:
    """Extra keyword arguments for mlxtend's ``association_rules`` as installed.

    Returns ``{"num_itemsets": n_transactions}`` when ``func`` accepts ``num_itemsets``
    (mlxtend ≥ 0.23.2), else ``{}`` (mlxtend ≤ 0.23.1).
    """
    parameters = inspect.signature(func).parameters
    return {"num_itemsets": n_transactions} if "num_itemsets" in parameters else {}


def mine_rules(transactions: Iterable[Iterable[str]], *,
               min_support: float = DEFAULT_MIN_SUPPORT,
               min_confidence: float = DEFAULT_MIN_CONFIDENCE,
               min_lift: float = DEFAULT_MIN_LIFT,
               max_len: int = DEFAULT_MAX_LEN, algorithm: str = "fpgrowth",
               prune_redundant: bool = True,
               relationship: RelationshipSample | None = None) -> list[Rule]:
    """Mine ``{elements} → scene`` rules from transactions.

    Parameters
    ----------
    transactions : iterable of iterables of str
        Each holds element names and exactly one scene item ``"scene=<name>"``
        (see :func:`scene_item`).
    min_support : float in (0, 1], default=0.05
        Minimum support of the itemset ``antecedent ∪ {scene}``.
    min_confidence : float in [0, 1], default=0.5
        Minimum confidence P(scene | antecedent).
    min_lift : float ≥ 0, default=1.0
        Rules need lift *strictly* above it; the default drops rules whose antecedent
        is independent of (or repels) the scene.
    max_len : int ≥ 1, default=3
        Maximum number of elements in an antecedent (itemsets of up to ``max_len + 1``
        items are mined).
    algorithm : {"fpgrowth", "apriori"}, default="fpgrowth"
        mlxtend's frequent-itemset algorithm; both give the same rules.
    prune_redundant : bool, default=True
        Drop a rule ``A → s`` when a kept rule ``B → s`` with ``B ⊊ A`` has at least its
        confidence (within 1e-12): the extra elements add nothing (Bayardo's minimum
        improvement > 0). Lift is confidence / P(s), so it never improves either.
    relationship : RelationshipSample, optional
        When given, a rule ``A → s`` is kept only if every element of ``A`` is listed
        under ``s`` ([Dual-task] step iii mines the reviewed sample).

    Returns
    -------
    list of Rule
        Sorted by scene, then confidence, lift and support (descending), then antecedent.

    Examples
    --------
    >>> t = [{"bed", "scene=bedroom"}, {"bed", "scene=bedroom"}, {"desk", "scene=office"}]
    >>> [str(r) for r in mine_rules(t, min_support=0.3, min_confidence=0.9)]
    ['{bed} → bedroom', '{desk} → office']
    """
    transactions = [_check_transaction(t, i) for i, t in enumerate(transactions)]
    if not transactions:
        raise ValueError("transactions is empty; pass at least one labeled scene")
    import pandas as pd
    from mlxtend.preprocessing import TransactionEncoder

    encoder = TransactionEncoder().fit(transactions)
    onehot = pd.DataFrame(encoder.transform(transactions), columns=encoder.columns_)
    params = _check_mining_params(min_support, min_confidence, min_lift, max_len, algorithm,
                                  prune_redundant)
    return _mine_onehot(onehot, *params, relationship)


def _check_transaction(transaction: Iterable[str], index: int) -> list[str]:
    if isinstance(transaction, str):
        raise ValueError(f"transaction {index} is the string {transaction!r}; each "
                         "transaction must be a collection of item names")
    items = list(dict.fromkeys(transaction))
    if any(not isinstance(item, str) for item in items):
        raise ValueError(f"transaction {index} holds non-string items {items!r}")
    scenes = [item for item in items if item.startswith(SCENE_ITEM_PREFIX)]
    if len(scenes) != 1:
        raise ValueError(f"transaction {index} must hold exactly one scene item "
                         f"'{SCENE_ITEM_PREFIX}<name>', got {scenes or 'none'}; add the "
                         "scene with rules.association.scene_item(name)")
    return items


def _check_mining_params(min_support: float, min_confidence: float, min_lift: float,
                         max_len: int, algorithm: str, prune_redundant: bool
                         ) -> tuple[float, float, float, int, str, bool]:
    """Validated mining parameters (shared by :func:`mine_rules` and :class:`RuleMiner`)."""
    # 0 would enumerate every itemset
    return (check_param(min_support, "min_support", numbers.Real, min_val=0, max_val=1,
                        include_boundaries="right"),
            check_param(min_confidence, "min_confidence", numbers.Real, min_val=0, max_val=1),
            check_param(min_lift, "min_lift", numbers.Real, min_val=0),
            check_param(max_len, "max_len", numbers.Integral, min_val=1),
            check_choice(algorithm, "algorithm", ALGORITHMS),
            check_bool(prune_redundant, "prune_redundant"))


def _onehot_frame(present: np.ndarray, labels: np.ndarray, element_names: Sequence[str],
                  scene_names: Sequence[str]) -> pd.DataFrame:
    # present: bool (n, E); labels: int64 (n,) in [0, S); names validated.
    # Same columns as TransactionEncoder on the transactions these rows describe.
    import pandas as pd

    scenes = np.zeros((len(labels), len(scene_names)), dtype=bool)
    scenes[np.arange(len(labels)), labels] = True
    frame = pd.DataFrame(np.hstack([present, scenes]),
                         columns=[*element_names, *map(scene_item, scene_names)])
    return frame.loc[:, frame.any(axis=0)]


def _mine_onehot(onehot: pd.DataFrame, min_support: float, min_confidence: float,
                 min_lift: float, max_len: int, algorithm: str, prune_redundant: bool,
                 relationship: RelationshipSample | None) -> list[Rule]:
    # onehot: bool DataFrame (n_transactions, n_items), one scene item set per row.
    from mlxtend import frequent_patterns

    find_itemsets = getattr(frequent_patterns, algorithm)
    itemsets = find_itemsets(onehot, min_support=min_support, use_colnames=True,
                             max_len=max_len + 1)
    if itemsets.empty:
        log.warning("no itemset reaches min_support=%g in %d transactions: no rule mined",
                    min_support, len(onehot))
        return []
    with np.errstate(divide="ignore", invalid="ignore"):  # metrics we drop divide by 0
        table = frequent_patterns.association_rules(
            itemsets, metric="confidence", min_threshold=min_confidence,
            **association_rules_kwargs(frequent_patterns.association_rules, len(onehot)))
    mined = []
    for antecedent, consequent, support, confidence, lift in zip(
            table["antecedents"], table["consequents"], table["support"],
            table["confidence"], table["lift"], strict=True):  # one row per rule
        if len(consequent) != 1:
            continue
        (item,) = consequent
        # lift rounded to 12 decimals, so that an exact 1 computed as 1 + 2e-16 is 1
        if not item.startswith(SCENE_ITEM_PREFIX) or not round(lift, 12) > min_lift:
            continue
        rule = Rule(frozenset(antecedent), item[len(SCENE_ITEM_PREFIX):], float(support),
                    min(float(confidence), 1.0), float(lift))
        if relationship is None or relationship.allows(rule.antecedent, rule.scene):
            mined.append(rule)
    if prune_redundant:
        mined = _prune_redundant(mined)
    log.info("mined %d scene rules from %d transactions (%d frequent itemsets)",
             len(mined), len(onehot), len(itemsets))
    return sort_rules(mined)


#: Confidences closer than this are equal (mlxtend computes them from rounded supports).
_CONFIDENCE_TOL = 1e-12


def _prune_redundant(mined: list[Rule]) -> list[Rule]:
    # A → s is redundant when some B ⊊ A has a rule B → s of confidence >= conf(A); every
    # frequent sub-rule with a higher confidence passes the same filters, so looking
    # only among the mined rules is enough.
    confidence = {(r.antecedent, r.scene): r.confidence for r in mined}

    def redundant(rule: Rule) -> bool:
        items = sorted(rule.antecedent)
        return any(confidence.get((frozenset(sub), rule.scene), -1.0)
                   >= rule.confidence - _CONFIDENCE_TOL
                   for k in range(1, len(items)) for sub in itertools.combinations(items, k))

    return [r for r in mined if not redundant(r)]


def sort_rules(rules: Iterable[Rule]) -> list[Rule]:
    """Rules by scene name, then confidence, lift, support (descending), then antecedent."""
    return sorted(rules, key=lambda r: (r.scene, -r.confidence, -r.lift, -r.support,
                                        len(r.antecedent), sorted(r.antecedent)))
