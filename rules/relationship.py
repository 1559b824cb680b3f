"""The scene-element relationship sample ([Dual-task] §3.3 (1), steps i-ii).

Step (i) keeps, for every scene type, the elements whose occurrence probability is
*strictly* greater than a threshold (0.85 in the paper). Step (ii) is a person's review:
the sample is written as a small commented YAML file that can be edited by hand and
read back (with validation) to re-mine the rules. Mining then keeps a rule
``A → scene`` only when every element of ``A`` is listed under that scene.

File format (version 1)::

    format: scene-element-relationship
    version: 1
    threshold: 0.85          # the occurrence threshold of step (i); null if hand-made
    scenes:
      "office":
        - "chair"            # P(present | office) = 0.97
        - "board"            # P(present | office) = 0.90
      "hospital": []         # no element passed the threshold

Scenes left out of the file have no characteristic element.
"""

from __future__ import annotations

import json
import logging
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike

from estimator_base import check_param
from rules._io import write_text_atomic
from rules._validation import RuleFileError, check_names
from rules.defaults import DEFAULT_OCCURRENCE_THRESHOLD

log = logging.getLogger(__name__)

RELATIONSHIP_FORMAT = "scene-element-relationship"
RELATIONSHIP_VERSION = 1

_HEADER = """\
# Scene-element relationship sample ([Dual-task], section 3.3, steps i-ii).
# Under each scene: the elements whose occurrence probability P(present | scene) in the
# training scenes was greater than `threshold` (the value is in the comment).
# Review it: delete an element a person would not use to recognise the scene, or add
# one (an element class name of the taxonomy). Then mine the rules from it:
#   hybrid rules mine --data DIR --relationship THIS_FILE --out rules.json
# A rule A -> scene is kept only when every element of A is listed under that scene.
"""


@dataclass(frozen=True)
class RelationshipSample:
    """Characteristic elements of each scene type.

    Parameters
    ----------
    elements : mapping of str to sequence of str
        Scene name → the names of its characteristic elements (order kept, no duplicates).
    threshold : float or None, default=None
        The occurrence threshold that produced the sample (provenance only); None for a
        hand-made sample.
    """

    elements: Mapping[str, tuple[str, ...]]
    threshold: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.elements, Mapping):
            raise ValueError(f"elements must map scene names to element names, got "
                             f"{type(self.elements).__name__}")
        normalised = {}
        for scene, names in self.elements.items():
            if not isinstance(scene, str) or not scene:
                raise ValueError(f"scene names must be non-empty strings, got {scene!r}")
            names = () if names is None else names
            if isinstance(names, str) or not isinstance(names, Sequence):
                raise ValueError(f"the elements of scene {scene!r} must be a list of names, "
                                 f"got {names!r}")
            normalised[scene] = check_names(names, f"elements of scene {scene!r}") if names else ()
        object.__setattr__(self, "elements", normalised)
        if self.threshold is not None:
            object.__setattr__(self, "threshold", check_param(self.threshold, "threshold", numbers.Real,
                                                         min_val=0, max_val=1))

    def elements_of(self, scene: str) -> tuple[str, ...]:
        """The characteristic elements of ``scene`` (empty when the scene is not listed)."""
        return self.elements.get(scene, ())

    def allows(self, antecedent: frozenset[str], scene: str) -> bool:
        """True when every element of ``antecedent`` is listed under ``scene``."""
        return antecedent <= set(self.elements_of(scene))

    def check_names(self, element_names: Sequence[str], scene_names: Sequence[str]) -> None:
        """Raise ``ValueError`` when the sample names a scene or element outside the taxonomy."""
        unknown_scenes = sorted(set(self.elements) - set(scene_names))
        if unknown_scenes:
            raise ValueError(f"relationship sample lists unknown scene(s) "
                             f"{', '.join(unknown_scenes)}; expected scenes from "
                             f"{', '.join(scene_names)}")
        for scene, names in self.elements.items():
            unknown = sorted(set(names) - set(element_names))
            if unknown:
                raise ValueError(f"relationship sample lists unknown element(s) "
                                 f"{', '.join(unknown)} under {scene!r}; expected elements "
                                 f"from {', '.join(element_names)}")

    def to_dict(self) -> dict:
        """The sample as plain data: ``{"threshold": ..., "scenes": {scene: [element, ...]}}``."""
        return {"threshold": self.threshold,
                "scenes": {scene: list(names) for scene, names in self.elements.items()}}

    @classmethod
    def from_dict(cls, data: Mapping, source: str = "relationship sample") -> RelationshipSample:
        """Build a sample from :meth:`to_dict` output; raises :class:`RuleFileError`."""
        if not isinstance(data, Mapping) or not isinstance(data.get("scenes", {}), Mapping):
            raise RuleFileError(f"{source}: expected a mapping with a 'scenes' mapping "
                                f"(scene -> list of elements), got {data!r}")
        try:
            return cls(dict(data.get("scenes", {})), data.get("threshold"))
        except ValueError as exc:
            raise RuleFileError(f"{source}: {exc}") from None

    def to_yaml(self, occurrence: Mapping[str, Mapping[str, float]] | None = None) -> str:
        """The commented, hand-editable YAML text of the sample (see the module docstring).

        ``occurrence`` (scene → element → probability), when given, is written as a
        comment beside each element.
        """
        lines = [_HEADER.rstrip("\n"), f"format: {RELATIONSHIP_FORMAT}",
                 f"version: {RELATIONSHIP_VERSION}",
                 f"threshold: {'null' if self.threshold is None else self.threshold}",
                 "scenes:" if self.elements else "scenes: {}"]
        for scene, names in self.elements.items():
            lines.append(f"  {json.dumps(scene)}:" + ("" if names else " []"))
            for name in names:
                p = (occurrence or {}).get(scene, {}).get(name)
                note = "" if p is None else f"  # P(present | {scene}) = {p:.3f}"
                lines.append(f"    - {json.dumps(name)}{note}")
        return "\n".join(lines) + "\n"

    def save(self, path: str | os.PathLike,
             occurrence: Mapping[str, Mapping[str, float]] | None = None) -> Path:
        """Write :meth:`to_yaml` to ``path`` atomically."""
        return write_text_atomic(path, self.to_yaml(occurrence))

    @classmethod
    def load(cls, path: str | os.PathLike) -> RelationshipSample:
        """Read a sample written by :meth:`save` (or by hand; JSON is valid YAML too).

        Raises
        ------
        RuleFileError
            If the file is not YAML, names another format, has an unknown version or
            holds malformed entries.
        """
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            # PyYAML's messages span lines (the problem, then where); keep them on one
            raise RuleFileError(f"{path}: not a valid YAML file ({' '.join(str(exc).split())})"
                                ) from None
        if not isinstance(data, Mapping) or data.get("format") != RELATIONSHIP_FORMAT:
            raise RuleFileError(f"{path}: not a relationship sample (expected 'format: "
                                f"{RELATIONSHIP_FORMAT}' at the top level)")
        if data.get("version") != RELATIONSHIP_VERSION:
            raise RuleFileError(f"{path}: relationship sample version {data.get('version')!r} "
                                f"is not supported; this build reads version "
                                f"{RELATIONSHIP_VERSION}")
        return cls.from_dict(data, source=str(path))


def relationship_sample(occurrence: ArrayLike, element_names: Sequence[str],
                        scene_names: Sequence[str], *,
                        threshold: float = DEFAULT_OCCURRENCE_THRESHOLD) -> RelationshipSample:
    """Step (i): the elements of each scene with occurrence probability > ``threshold``.

    Parameters
    ----------
    occurrence : array-like of shape (n_scenes, n_elements), float in [0, 1] or NaN
        ``P(element present | scene)``, e.g. from :func:`rules.occurrence_table`; NaN
        (a scene without samples) never passes.
    element_names : sequence of str, length n_elements
    scene_names : sequence of str, length n_scenes
    threshold : float, default=0.85
        Strict lower bound: an element at exactly the threshold is excluded.

    Returns
    -------
    RelationshipSample
        Every scene listed (possibly with no element), elements in ``element_names`` order.

    Examples
    --------
    >>> relationship_sample([[0.9, 0.85], [1.0, 0.2]], ["bed", "wall"],
    ...                     ["bedroom", "office"]).elements
    {'bedroom': ('bed',), 'office': ('bed',)}
    """
    element_names = check_names(element_names, "element_names")
    scene_names = check_names(scene_names, "scene_names")
    threshold = check_param(threshold, "threshold", numbers.Real, min_val=0, max_val=1)
    table = np.asarray(occurrence, dtype=np.float64)
    if table.shape != (len(scene_names), len(element_names)):
        raise ValueError(f"occurrence must have shape (n_scenes, n_elements) = "
                         f"({len(scene_names)}, {len(element_names)}), got {table.shape}")
    finite = table[np.isfinite(table)]
    if finite.size and (finite.min() < 0 or finite.max() > 1):
        raise ValueError("occurrence holds probabilities outside [0, 1]; pass the output of "
                         "occurrence_table")
    return _relationship(table, element_names, scene_names, threshold)


def _relationship(table: np.ndarray, element_names: tuple[str, ...],
                  scene_names: tuple[str, ...], threshold: float) -> RelationshipSample:
    # table: (n_scenes, n_elements) probabilities or NaN; names and threshold validated
    keep = np.nan_to_num(table, nan=-1.0) > threshold
    names = np.asarray(element_names, dtype=object)
    return RelationshipSample({scene: tuple(names[keep[s]].tolist())
                               for s, scene in enumerate(scene_names)}, threshold)
