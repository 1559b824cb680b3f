"""Scene correction by scene-element rules, with an explanation ([Dual-task] §3.3 (2)).

The scoring rule
----------------
Given the model's scene probabilities ``p`` (one per scene), the elements present in
the final labels, the rules and a similarity threshold ``δ``:

1. **Candidates.** The model's answer is ``top = argmax p`` (first index on ties). A
   scene ``s`` is a close candidate when ``p[top] − p[s] < δ`` (strictly; gaps are
   rounded to 12 decimals first, so decimal inputs exactly δ apart are *not* close).
   With a single candidate the model's answer stands and no rule is evaluated.
2. **Fired rules.** A rule ``A → s`` fires when ``s`` is a candidate and every element
   of ``A`` is present.
3. **Exclusive elements.** For candidate ``c``, an element is exclusive when it belongs
   to the antecedent of a rule of ``c`` that fired and to no antecedent of any rule
   (fired or not) of the other candidates. This is [Dual-task]'s parlor/office case: the
   parlor's elements also occur in offices, but a board or a bookshelf occurs only in
   the office's rules, so seeing one decides for the office.
4. **Score.** Each candidate gets the key ``(number of exclusive elements, best
   confidence of its fired rules, best lift of its fired rules)`` (0 where none fired),
   compared lexicographically; the model's probability breaks ties. The chosen scene
   is the candidate with the largest ``(key, p)``. Hence when no rule fires, or the
   rules give the model's answer a key no smaller than every other candidate's, the
   model's answer stands.
"""

from __future__ import annotations

import logging
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import check_param
from rules._validation import (
    check_names,
    check_present,
    check_rule_names,
    check_scene_probs,
)
from rules.association import Rule, sort_rules
from rules.defaults import DEFAULT_DELTA

log = logging.getLogger(__name__)

#: Decimals kept of a probability gap before comparing it with δ.
_GAP_DECIMALS = 12


@dataclass(frozen=True)
class CandidateScore:
    """The rule evidence for one close candidate scene.

    Attributes
    ----------
    scene : str
    probability : float
        The model's probability of the scene.
    fired : tuple of Rule
        Rules of this scene whose antecedent is present (best first).
    exclusive : tuple of str
        Present elements found in this scene's fired rules and in no rule of the other
        candidates (sorted).
    """

    scene: str
    probability: float
    fired: tuple[Rule, ...]
    exclusive: tuple[str, ...]

    @property
    def best_confidence(self) -> float:
        return max((r.confidence for r in self.fired), default=0.0)

    @property
    def best_lift(self) -> float:
        return max((r.lift for r in self.fired), default=0.0)

    @property
    def key(self) -> tuple[int, float, float]:
        """``(len(exclusive), best_confidence, best_lift)``: what the rules say."""
        return (len(self.exclusive), self.best_confidence, self.best_lift)

    def to_dict(self) -> dict:
        return {"scene": self.scene, "probability": self.probability,
                "exclusive": list(self.exclusive), "best_confidence": self.best_confidence,
                "best_lift": self.best_lift, "fired": [r.to_dict() for r in self.fired]}


@dataclass(frozen=True)
class Correction:
    """The outcome of :func:`correct`.

    Attributes
    ----------
    scene : str
        The chosen scene.
    model_scene : str
        The model's answer (argmax of the probabilities).
    changed : bool
        ``scene != model_scene``.
    candidates : tuple of str
        Scenes within δ of the top, by decreasing probability (the top first).
    scores : tuple of CandidateScore
        One per candidate, same order; empty with a single candidate.
    fired : tuple of Rule
        Every rule that fired, over all candidates.
    explanation : str
        One line saying what was decided and why.
    delta : float
        The similarity threshold used.
    margin : float
        Probability gap between the top scene and the second one (inf with one scene).
    scoring : str, default="rules"
        ``"rules"`` (this module's scoring), ``"likelihood"``
        (:class:`rules.SceneLikelihood`) or ``"logistic"`` (:class:`rules.SceneLogistic`);
        under the last two ``delta`` is 0 and nothing fires.
    posterior : tuple of float
        Likelihood and logistic scoring: the corrected probability of every scene; empty
        otherwise.
    """

    scene: str
    model_scene: str
    changed: bool
    candidates: tuple[str, ...]
    scores: tuple[CandidateScore, ...]
    fired: tuple[Rule, ...]
    explanation: str
    delta: float
    margin: float
    scoring: str = "rules"
    posterior: tuple[float, ...] = ()

    def to_dict(self) -> dict:
        """Plain data for a JSON report."""
        return {"scene": self.scene, "model_scene": self.model_scene, "changed": self.changed,
                "candidates": list(self.candidates), "delta": self.delta,
                "margin": self.margin if np.isfinite(self.margin) else None,
                "explanation": self.explanation, "scoring": self.scoring,
                "posterior": list(self.posterior),
                "scores": [s.to_dict() for s in self.scores],
                "fired": [r.to_dict() for r in self.fired]}


def correct(scene_probs: ArrayLike, elements_present: Iterable[str] | np.ndarray,
            rules: Sequence[Rule], delta: float = DEFAULT_DELTA, *,
            scene_names: Sequence[str], element_names: Sequence[str] | None = None
            ) -> Correction:
    """Correct the model's scene with the rules when close scenes compete.

    Parameters
    ----------
    scene_probs : array-like of shape (n_scenes,), float in [0, 1], summing to 1
        The model's scene probabilities, aligned with ``scene_names``.
    elements_present : set of str, or ndarray of shape (n_elements,), bool
        Elements present in the final point labels (names, or a mask aligned with
        ``element_names``), e.g. from :func:`rules.presence_matrix`.
    rules : sequence of Rule
        Mined rules (:func:`rules.mine_rules`, :attr:`RuleMiner.rules_`).
    delta : float in [0, 1], default=0.1
        Scene similarity threshold δ: scenes whose probability is less than δ below
        the top one are close candidates.
    scene_names : sequence of str
        Names of the scenes, in the order of ``scene_probs``.
    element_names : sequence of str, optional
        Element vocabulary; required for a boolean ``elements_present``, and used to
        check the names otherwise.

    Returns
    -------
    Correction
        Chosen scene, changed flag, candidates, per-candidate scores, fired rules and a
        one-line explanation. The scoring rule is in this module's docstring.

    Examples
    --------
    >>> rules = [Rule({"board"}, "office", 0.2, 1.0, 2.5), Rule({"sofa"}, "parlor", 0.2, 0.6, 2.0)]
    >>> c = correct([0.45, 0.40, 0.15], {"sofa", "board"}, rules, 0.1,
    ...             scene_names=["parlor", "office", "bedroom"])
    >>> c.scene, c.changed
    ('office', True)
    """
    scene_names = check_names(scene_names, "scene_names")
    if element_names is not None:
        element_names = check_names(element_names, "element_names")
    probs = check_scene_probs(scene_probs, len(scene_names))
    present = check_present(elements_present, element_names)
    rules = list(rules)
    if any(not isinstance(r, Rule) for r in rules):
        raise ValueError("rules must be rules.Rule objects (load a file with "
                         "RuleMiner.from_file or rules.load_rule_file)")
    check_rule_names(rules, element_names, scene_names)
    delta = check_param(delta, "delta", numbers.Real, min_val=0, max_val=1)
    return _correct(probs, present, rules, delta, scene_names)


def _correct(probs: np.ndarray, present: frozenset[str], rules: list[Rule], delta: float,
             scene_names: tuple[str, ...]) -> Correction:
    # inputs validated by correct()
    order = np.argsort(-probs, kind="stable")
    top = scene_names[order[0]]
    gaps = np.round(probs[order[0]] - probs[order], _GAP_DECIMALS)
    margin = float(gaps[1]) if len(order) > 1 else float("inf")
    close = gaps < delta
    close[0] = True  # the top is its own candidate, also when δ = 0
    candidates = tuple(scene_names[i] for i in order[close])
    if len(candidates) == 1:
        second = f" to {scene_names[order[1]]}" if len(order) > 1 else ""
        reason = ("the rules are off (δ=0)" if delta == 0
                  else f"margin {margin:.3f}{second} is not below δ={delta:g}")
        return Correction(top, top, False, candidates, (), (), f"{top} kept: {reason}",
                          delta, margin)

    by_scene = {c: [r for r in rules if r.scene == c] for c in candidates}
    mentioned = {c: frozenset().union(*(r.antecedent for r in by_scene[c])) for c in candidates}
    scores = []
    for i, c in zip(order, candidates, strict=False):  # a handful of candidates
        fired = tuple(sort_rules(r for r in by_scene[c] if r.antecedent <= present))
        others = frozenset().union(*(mentioned[o] for o in candidates if o != c))
        exclusive = frozenset().union(*(r.antecedent for r in fired)) - others
        scores.append(CandidateScore(c, float(probs[i]), fired, tuple(sorted(exclusive))))
    best = max(scores, key=lambda s: (s.key, s.probability))  # first max: the top on ties
    fired_all = tuple(r for s in scores for r in s.fired)
    explanation = _explain(best, scores, candidates, delta)
    log.debug("scene correction: %s", explanation)
    return Correction(best.scene, top, best.scene != top, candidates, tuple(scores),
                      fired_all, explanation, delta, margin)


def _explain(best: CandidateScore, scores: list[CandidateScore], candidates: tuple[str, ...],
             delta: float) -> str:
    top = scores[0]
    close = f"{', '.join(candidates)} within δ={delta:g}"
    if not any(s.fired for s in scores):
        return f"{top.scene} kept: no rule fired for the close candidates {close}"
    if best is top:
        runner = max(scores[1:], key=lambda s: (s.key, s.probability))
        if runner.key == top.key:
            return (f"{top.scene} kept: the rules do not separate it from {runner.scene} "
                    f"({close})")
        return f"{top.scene} kept ({close}): {_reason(top, runner)}"
    return f"{top.scene} → {best.scene} ({close}): {_reason(best, top)}"


def _reason(winner: CandidateScore, loser: CandidateScore) -> str:
    # the first component of the key on which the winner beats the loser; a winner
    # with a larger key has at least one fired rule
    if winner.key[0] > loser.key[0]:
        rule = next(r for r in winner.fired if r.antecedent & set(winner.exclusive))
        return (f"{', '.join(winner.exclusive)} present, which no rule of the other "
                f"candidates uses; rule {rule} (confidence {rule.confidence:.2f}, lift "
                f"{rule.lift:.2f})")
    rule = winner.fired[0]
    return (f"best rule {rule} (confidence {rule.confidence:.2f}, lift {rule.lift:.2f}) beats "
            f"{loser.scene}'s best (confidence {loser.best_confidence:.2f}, lift "
            f"{loser.best_lift:.2f})")
