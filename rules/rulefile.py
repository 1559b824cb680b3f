"""The versioned rules file (JSON).

Layout of format version 1 (``docs/rules.md`` has a full example)::

    {
      "format": "hybrid-scene-rules",
      "version": 1,
      "parameters": {"min_support": 0.05, "min_confidence": 0.5, "min_lift": 1.0, "max_len": 3,
                     "presence_min_points": 50, "presence_min_fraction": 0.005,
                     "occurrence_threshold": 0.85, "algorithm": "fpgrowth",
                     "prune_redundant": true},
      "taxonomy": {"classes": ["wall", ...], "scenes": ["bedroom", ...]},
      "n_samples": {"bedroom": 20, ...},
      "occurrence": {"bedroom": {"wall": 1.0, ...}, "hospital": null, ...},
      "relationship": {"threshold": 0.85, "scenes": {"bedroom": ["bed", ...], ...}},
      "rules": [{"antecedent": ["bed"], "scene": "bedroom", "support": 0.16,
                 "confidence": 1.0, "lift": 6.0}, ...]
    }

``occurrence`` is null for a scene type without samples. Loading checks the format
marker and version, the taxonomy, that every rule and the relationship sample use its
names, and the shapes of the statistics; any problem raises :class:`RuleFileError`
naming the file and the entry.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rules._io import write_text_atomic
from rules._validation import RuleFileError, check_names, check_rule_names
from rules.association import Rule
from rules.relationship import RelationshipSample

RULES_FORMAT = "hybrid-scene-rules"
RULES_VERSION = 1
#: Format versions this build reads.
SUPPORTED_VERSIONS: tuple[int, ...] = (1,)
_TOP_KEYS = ("format", "version", "parameters", "taxonomy", "n_samples", "occurrence",
             "relationship", "rules")


@dataclass(frozen=True)
class RuleFile:
    """The contents of a rules file.

    Attributes
    ----------
    parameters : dict
        The mining parameters (:class:`rules.RuleMiner` keyword arguments).
    element_names, scene_names : tuple of str
        The taxonomy the rules refer to.
    n_samples : ndarray of shape (n_scenes,), int64
        Training samples per scene type.
    occurrence : ndarray of shape (n_scenes, n_elements), float64
        P(present | scene); NaN rows for scene types without samples.
    relationship : RelationshipSample
    rules : tuple of Rule
    """

    parameters: dict
    element_names: tuple[str, ...]
    scene_names: tuple[str, ...]
    n_samples: np.ndarray
    occurrence: np.ndarray
    relationship: RelationshipSample
    rules: tuple[Rule, ...]

    def to_dict(self) -> dict:
        """The JSON-ready contents, in the layout of the module docstring."""
        occurrence = {
            scene: None if not np.isfinite(row).all()
            else {e: float(p) for e, p in zip(self.element_names, row, strict=True)}
            for scene, row in zip(self.scene_names, self.occurrence, strict=True)}
        return {"format": RULES_FORMAT, "version": RULES_VERSION,
                "parameters": dict(self.parameters),
                "taxonomy": {"classes": list(self.element_names),
                             "scenes": list(self.scene_names)},
                "n_samples": {s: int(n) for s, n in zip(self.scene_names, self.n_samples,
                                                        strict=True)},
                "occurrence": occurrence, "relationship": self.relationship.to_dict(),
                "rules": [r.to_dict() for r in self.rules]}

    def save(self, path: str | os.PathLike) -> Path:
        """Write the file atomically (temporary file in the same folder, then rename)."""
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def from_dict(cls, data: object, source: str = "rules file") -> RuleFile:
        """Validate and build from parsed JSON; raises :class:`RuleFileError`."""
        if not isinstance(data, Mapping) or data.get("format") != RULES_FORMAT:
            raise RuleFileError(f"{source}: not a rules file (expected a JSON object with "
                                f'"format": "{RULES_FORMAT}")')
        version = data.get("version")
        if version not in SUPPORTED_VERSIONS:
            raise RuleFileError(f"{source}: rules format version {version!r} is not supported; "
                                f"this build reads version(s) "
                                f"{', '.join(map(str, SUPPORTED_VERSIONS))}; re-mine it with "
                                "`hybrid rules mine` or upgrade the toolkit")
        missing = [k for k in _TOP_KEYS if k not in data]
        unknown = sorted(set(data) - set(_TOP_KEYS))
        if missing or unknown:
            raise RuleFileError(f"{source}: missing key(s) {missing}, unknown key(s) "
                                f"{unknown}; version {version} has exactly "
                                f"{', '.join(_TOP_KEYS)}")
        parameters = data["parameters"]
        if not isinstance(parameters, Mapping):
            raise RuleFileError(f"{source}: 'parameters' must be a mapping, got {parameters!r}")
        taxonomy = data["taxonomy"]
        try:
            elements = check_names(taxonomy["classes"], "taxonomy.classes")
            scenes = check_names(taxonomy["scenes"], "taxonomy.scenes")
        except (KeyError, TypeError, ValueError) as exc:
            raise RuleFileError(f"{source}: malformed taxonomy ({exc}); expected "
                                '{"classes": [...], "scenes": [...]}') from None
        n_samples = _per_scene(data["n_samples"], scenes, source, "n_samples",
                               lambda n: _sample_count(n, source))
        occurrence = _per_scene(data["occurrence"], scenes, source, "occurrence",
                                lambda row: _occurrence_row(row, elements, source))
        rules = tuple(Rule.from_dict(r, f"{source}: rules[{i}]")
                      for i, r in enumerate(_as_list(data["rules"], source, "rules")))
        relationship = RelationshipSample.from_dict(data["relationship"], f"{source}: relationship")
        try:
            check_rule_names(rules, elements, scenes)
            relationship.check_names(elements, scenes)
        except ValueError as exc:
            raise RuleFileError(f"{source}: {exc}") from None
        return cls(dict(parameters), elements, scenes, np.asarray(n_samples, dtype=np.int64),
                   np.asarray(occurrence, dtype=np.float64).reshape(len(scenes), len(elements)),
                   relationship, rules)

    @classmethod
    def load(cls, path: str | os.PathLike) -> RuleFile:
        """Read and validate a rules file; raises :class:`RuleFileError` or ``OSError``."""
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise RuleFileError(f"{path}: not a JSON rules file ({exc})") from None
        return cls.from_dict(data, str(path))


def load_rule_file(path: str | os.PathLike) -> RuleFile:
    """Read and validate a rules file (see :meth:`RuleFile.load`)."""
    return RuleFile.load(path)


def _as_list(value: object, source: str, key: str) -> list:
    if not isinstance(value, list):
        raise RuleFileError(f"{source}: {key!r} must be a list, got {type(value).__name__}")
    return value


def _per_scene(value: object, scenes: tuple[str, ...], source: str, key: str,
               convert: Callable[[object], object]) -> list:
    if not isinstance(value, Mapping) or set(value) != set(scenes):
        got = sorted(value) if isinstance(value, Mapping) else type(value).__name__
        raise RuleFileError(f"{source}: {key!r} must map every scene of the taxonomy "
                            f"({', '.join(scenes)}) to a value, got {got}")
    return [convert(value[s]) for s in scenes]


def _sample_count(value: object, source: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise RuleFileError(f"{source}: n_samples values must be integers >= 0, got {value!r}")
    return value


def _occurrence_row(row: object, elements: tuple[str, ...], source: str) -> list[float]:
    if row is None:
        return [math.nan] * len(elements)
    ok = isinstance(row, Mapping) and set(row) == set(elements) and all(
        isinstance(p, int | float) and not isinstance(p, bool) and 0 <= p <= 1
        for p in row.values())
    if not ok:
        raise RuleFileError(f"{source}: each occurrence entry must be null or map every "
                            f"element class to a probability in [0, 1], got {row!r}")
    return [float(row[e]) for e in elements]
