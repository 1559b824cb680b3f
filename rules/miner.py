"""`RuleMiner`: occurrence statistics → relationship sample → association rules, fitted
from per-scene element point counts, saved to and loaded from a rules file."""

from __future__ import annotations

import logging
import numbers
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import BaseEstimator, check_param
from rules._validation import (
    RuleFileError,
    check_counts,
    check_names,
    check_scene_labels,
)
from rules.association import Rule, _check_mining_params, _mine_onehot, _onehot_frame
from rules.correction import Correction, correct
from rules.defaults import (
    DEFAULT_DELTA,
    DEFAULT_MAX_LEN,
    DEFAULT_MIN_CONFIDENCE,
    DEFAULT_MIN_FRACTION,
    DEFAULT_MIN_LIFT,
    DEFAULT_MIN_POINTS,
    DEFAULT_MIN_SUPPORT,
    DEFAULT_OCCURRENCE_THRESHOLD,
)
from rules.occurrence import _occurrence, _presence
from rules.relationship import RelationshipSample, _relationship
from rules.rulefile import RuleFile

log = logging.getLogger(__name__)

#: The parameters of :func:`rules.association._check_mining_params`, in its order.
_MINING_PARAMS = ("min_support", "min_confidence", "min_lift", "max_len", "algorithm",
                  "prune_redundant")


class RuleMiner(BaseEstimator):
    """Mine scene-element association rules from labeled scenes ([Dual-task] §3.3).

    Parameters
    ----------
    min_support : float in (0, 1], default=0.05
        Minimum support of ``antecedent ∪ {scene}`` over all scenes.
    min_confidence : float in [0, 1], default=0.5
        Minimum confidence P(scene | antecedent).
    min_lift : float ≥ 0, default=1.0
        Rules need lift strictly above it (1: the antecedent makes the scene likelier).
    presence_min_points : int ≥ 1, default=50
        An element with at least this many points in a scene is present.
    presence_min_fraction : float in [0, 1], default=0.005
        ... or with at least this fraction of the scene's labeled points.
    occurrence_threshold : float in [0, 1], default=0.85
        Elements with occurrence probability strictly above it form the relationship
        sample ([Dual-task] step i).
    max_len : int ≥ 1, default=3
        Maximum number of elements in a rule's antecedent.
    algorithm : {"fpgrowth", "apriori"}, default="fpgrowth"
        mlxtend's frequent-itemset algorithm.
    prune_redundant : bool, default=True
        Drop ``A → s`` when a rule ``B → s`` with ``B ⊊ A`` is at least as confident
        (see :func:`rules.mine_rules`).

    Attributes
    ----------
    element_names_, scene_names_ : tuple of str
        The vocabularies of the fitted data.
    n_samples_ : ndarray of shape (n_scenes,), int64
        Training scenes per scene type.
    occurrence_ : ndarray of shape (n_scenes, n_elements), float64
        P(element present | scene); NaN rows for scene types without samples.
    relationship_ : RelationshipSample
        The scene-element relationship sample the rules were mined under.
    rules_ : list of Rule
        The mined rules, best first within each scene.

    Examples
    --------
    >>> counts = [[900, 0], [800, 0], [0, 700], [0, 600]]
    >>> miner = RuleMiner(min_support=0.2).fit(counts, [0, 0, 1, 1], ["bed", "board"],
    ...                                        ["bedroom", "office"])
    >>> [str(r) for r in miner.rules_]
    ['{bed} → bedroom', '{board} → office']
    """

    def __init__(self, *, min_support: float = DEFAULT_MIN_SUPPORT,
                 min_confidence: float = DEFAULT_MIN_CONFIDENCE,
                 min_lift: float = DEFAULT_MIN_LIFT,
                 presence_min_points: int = DEFAULT_MIN_POINTS,
                 presence_min_fraction: float = DEFAULT_MIN_FRACTION,
                 occurrence_threshold: float = DEFAULT_OCCURRENCE_THRESHOLD,
                 max_len: int = DEFAULT_MAX_LEN, algorithm: str = "fpgrowth",
                 prune_redundant: bool = True) -> None:
        self.min_support = min_support
        self.min_confidence = min_confidence
        self.min_lift = min_lift
        self.presence_min_points = presence_min_points
        self.presence_min_fraction = presence_min_fraction
        self.occurrence_threshold = occurrence_threshold
        self.max_len = max_len
        self.algorithm = algorithm
        self.prune_redundant = prune_redundant

    def _validate_params(self) -> dict[str, Any]:
        """The parameters, checked and normalised (``fit`` does it first).

        Returns
        -------
        dict
            :meth:`get_params`'s keys, values as Python
            int/float/str/bool.

        Raises
        ------
        ValueError
            A value out of range or an unknown algorithm.
        TypeError
            A value of the wrong type.
        """
        mining = _check_mining_params(self.min_support, self.min_confidence, self.min_lift,
                                      self.max_len, self.algorithm, self.prune_redundant)
        return {**dict(zip(_MINING_PARAMS, mining, strict=True)),
                "presence_min_points": check_param(self.presence_min_points,
                                                   "presence_min_points", numbers.Integral,
                                                   min_val=1),
                "presence_min_fraction": check_param(self.presence_min_fraction,
                                                     "presence_min_fraction", numbers.Real,
                                                     min_val=0, max_val=1),
                "occurrence_threshold": check_param(self.occurrence_threshold,
                                                    "occurrence_threshold", numbers.Real,
                                                    min_val=0, max_val=1)}

    def fit(self, element_counts: ArrayLike, scene_labels: ArrayLike,
            element_names: Sequence[str], scene_names: Sequence[str],
            relationship: RelationshipSample | None = None) -> RuleMiner:
        """Compute occurrence, the relationship sample and the rules.

        Parameters
        ----------
        element_counts : array-like of shape (n_samples, n_elements), non-negative int
            Points of each element class in each labeled scene.
        scene_labels : array-like of shape (n_samples,), int
            Scene type index of each sample, in [0, len(scene_names)).
        element_names : sequence of str, length n_elements
        scene_names : sequence of str
        relationship : RelationshipSample, optional
            A reviewed sample ([Dual-task] step ii) to mine under instead of the one
            computed with ``occurrence_threshold``.

        Returns
        -------
        self
        """
        params = self._validate_params()
        element_names = check_names(element_names, "element_names")
        scene_names = check_names(scene_names, "scene_names")
        counts = check_counts(element_counts, len(element_names))
        labels = check_scene_labels(scene_labels, len(counts), len(scene_names))
        if relationship is not None:
            if not isinstance(relationship, RelationshipSample):
                raise ValueError(f"relationship must be a RelationshipSample (e.g. "
                                 f"RelationshipSample.load(path)), got "
                                 f"{type(relationship).__name__}")
            relationship.check_names(element_names, scene_names)
        present = _presence(counts, params["presence_min_points"],
                            params["presence_min_fraction"])
        occurrence, n_per_scene = _occurrence(present, labels, len(scene_names))
        if relationship is None:
            relationship = _relationship(occurrence, element_names, scene_names,
                                         params["occurrence_threshold"])
        self.element_names_ = element_names
        self.scene_names_ = scene_names
        self.n_samples_ = n_per_scene
        self.occurrence_ = occurrence
        self.relationship_ = relationship
        self.rules_ = _mine_onehot(_onehot_frame(present, labels, element_names, scene_names),
                                   *(params[name] for name in _MINING_PARAMS), relationship)
        return self

    def present_elements(self, element_counts: ArrayLike) -> frozenset[str]:
        """Elements present in one scene, by the fitted presence thresholds.

        Parameters
        ----------
        element_counts : array-like of shape (n_elements,), non-negative int
            Points per element class (``np.bincount(labels, minlength=n_elements)``).
        """
        counts = np.asarray(element_counts)
        if counts.ndim != 1:
            raise ValueError(f"element_counts must have shape ({len(self.element_names_)},) "
                             f"for one scene, got {counts.shape}")
        counts = check_counts(counts[None], len(self.element_names_))
        mask = _presence(counts, self.presence_min_points, self.presence_min_fraction)[0]
        return frozenset(np.asarray(self.element_names_, dtype=object)[mask].tolist())

    def correct(self, scene_probs: ArrayLike, elements_present: Iterable[str] | np.ndarray, *,
                delta: float = DEFAULT_DELTA) -> Correction:
        """:func:`rules.correct` with the fitted rules and vocabularies."""
        return correct(scene_probs, elements_present, self.rules_, delta,
                       scene_names=self.scene_names_, element_names=self.element_names_)

    def occurrence_by_scene(self) -> dict[str, dict[str, float]]:
        """``occurrence_`` as scene → element → probability (scenes with samples only)."""
        return {s: dict(zip(self.element_names_, row.tolist(), strict=True))
                for s, row in zip(self.scene_names_, self.occurrence_, strict=True)
                if np.isfinite(row).all()}

    def save_relationship(self, path: str | os.PathLike) -> Path:
        """Write the relationship sample as commented YAML for review (step ii)."""
        return self.relationship_.save(path, self.occurrence_by_scene())

    def to_file(self, path: str | os.PathLike) -> Path:
        """Write the fitted miner as a versioned rules file (atomically)."""
        return RuleFile(self.get_params(), self.element_names_, self.scene_names_,
                        self.n_samples_, self.occurrence_, self.relationship_,
                        tuple(self.rules_)).save(path)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> RuleMiner:
        """A fitted miner from a rules file written by :meth:`to_file`.

        Raises
        ------
        RuleFileError
            If the file is malformed, of an unknown version or has invalid parameters.
        """
        contents = RuleFile.load(path)
        try:
            miner = cls(**contents.parameters)
            miner._validate_params()
        except (TypeError, ValueError) as exc:
            raise RuleFileError(f"{path}: invalid mining parameters ({exc}); valid keys: "
                                f"{', '.join(cls().get_params())}") from None
        miner.element_names_ = contents.element_names
        miner.scene_names_ = contents.scene_names
        miner.n_samples_ = contents.n_samples
        miner.occurrence_ = contents.occurrence
        miner.relationship_ = contents.relationship
        miner.rules_ = list(contents.rules)
        return miner


def mine_scene_rules(element_counts: ArrayLike, scene_labels: ArrayLike,
                     element_names: Sequence[str], scene_names: Sequence[str],
                     **params: object) -> list[Rule]:
    """Functional form of :class:`RuleMiner`: the rules mined from per-scene counts.

    ``params`` are :class:`RuleMiner`'s keyword arguments.
    """
    return RuleMiner(**params).fit(element_counts, scene_labels, element_names,
                                   scene_names).rules_
