"""Shared input checks for the public functions of :mod:`rules`.

Every public entry point validates its arguments once, here, and hands normalised
values (int64/float64 arrays, tuples and frozensets of names) to private functions
that assume valid data. Messages say what was given, what was expected and how to fix it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

#: Prefix of the scene item in a transaction (``scene=office``).
SCENE_ITEM_PREFIX = "scene="


class RuleFileError(ValueError):
    """A rules file or relationship-sample file that cannot be used: unreadable,
    of an unknown format version, or holding malformed entries."""


def check_names(names: Iterable[str], what: str) -> tuple[str, ...]:
    """Return ``names`` as a tuple of unique, non-empty strings.

    ``what`` names the vocabulary in messages (``"element_names"``, ``"scene_names"``).
    Names may not start with ``"scene="``, the prefix of scene items in transactions.
    """
    if isinstance(names, str):
        raise ValueError(f"{what} must be a sequence of names, got the single string "
                         f"{names!r}; wrap it in a list")
    names = tuple(names)
    bad = [n for n in names if not isinstance(n, str) or not n.strip()]
    if not names or bad:
        raise ValueError(f"{what} must be a non-empty sequence of non-empty strings, got "
                         f"{list(names)!r}")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"{what} must be unique; {', '.join(duplicates)} appear more than once")
    prefixed = [n for n in names if n.startswith(SCENE_ITEM_PREFIX)]
    if prefixed:
        raise ValueError(f"{what} may not start with {SCENE_ITEM_PREFIX!r} (the scene-item "
                         f"prefix of transactions), got {', '.join(prefixed)}; rename them")
    return names


def check_counts(element_counts: ArrayLike, n_elements: int | None = None) -> np.ndarray:
    """Return per-sample element point counts as an int64 array (n_samples, n_elements).

    Raises
    ------
    ValueError
        If the array is not 2-d, is empty, holds negative or non-integer values, or has
        a number of columns different from ``n_elements``.
    """
    counts = np.asarray(element_counts)
    if counts.ndim != 2 or 0 in counts.shape:
        hint = "; for one scene pass counts[None]" if counts.ndim == 1 else ""
        raise ValueError(f"element_counts must have shape (n_samples, n_elements) with at least "
                         f"one of each, got shape {counts.shape}{hint}")
    if not (np.issubdtype(counts.dtype, np.number) or counts.dtype == bool):
        raise ValueError(f"element_counts must be numeric point counts, got dtype {counts.dtype}")
    if not np.all(np.isfinite(counts)) or np.any(counts != np.round(counts)) or np.any(counts < 0):
        raise ValueError("element_counts must hold non-negative integer point counts (e.g. "
                         "np.bincount of the labels per scene); got negative, fractional or "
                         "NaN values")
    if n_elements is not None and counts.shape[1] != n_elements:
        raise ValueError(f"element_counts has {counts.shape[1]} columns but there are "
                         f"{n_elements} element names; pass one column per element")
    return np.ascontiguousarray(counts, dtype=np.int64)


def check_scene_labels(scene_labels: ArrayLike, n_samples: int, n_scenes: int) -> np.ndarray:
    """Return scene indices as an int64 array (n_samples,) with values in [0, n_scenes)."""
    labels = np.asarray(scene_labels)
    if labels.shape != (n_samples,):
        raise ValueError(f"scene_labels must have shape ({n_samples},), one scene index per "
                         f"row of element_counts, got shape {labels.shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        if not np.issubdtype(labels.dtype, np.floating) or np.any(labels != np.round(labels)):
            raise ValueError(f"scene_labels must be integer scene indices, got dtype "
                             f"{labels.dtype}")
    labels = labels.astype(np.int64)
    if labels.min() < 0 or labels.max() >= n_scenes:
        raise ValueError(f"scene_labels must lie in [0, {n_scenes - 1}] (indices into the "
                         f"{n_scenes} scene names), got [{labels.min()}, {labels.max()}]; drop "
                         "samples of unknown scene (-1) first")
    return labels


def check_bool(value: bool, name: str) -> bool:
    """Return ``value`` when it is a bool (numpy bools included)."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_choice(value: str, name: str, choices: Sequence[str]) -> str:
    """Return ``value`` when it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


#: Tolerance on the sum of scene probabilities (softmax output printed with few decimals).
PROBS_SUM_TOL = 0.01


def check_scene_probs(scene_probs: ArrayLike, n_scenes: int) -> np.ndarray:
    """Return scene probabilities as a float64 array (n_scenes,) in [0, 1] summing to 1
    within ``PROBS_SUM_TOL``."""
    try:
        probs = np.asarray(scene_probs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"scene_probs must be {n_scenes} numbers, one per scene name, got "
                         f"{scene_probs!r}") from None
    if probs.shape != (n_scenes,):
        raise ValueError(f"scene_probs must be {n_scenes} numbers, one per scene name, got "
                         f"shape {probs.shape}")
    if not np.all(np.isfinite(probs)) or probs.min() < 0 or probs.max() > 1:
        raise ValueError(f"scene_probs must lie in [0, 1], got {np.round(probs, 4).tolist()}")
    if abs(probs.sum() - 1.0) > PROBS_SUM_TOL:
        raise ValueError(f"scene_probs must sum to 1 (softmax output), got sum "
                         f"{probs.sum():.4f}; normalise them first")
    return probs


def check_present(elements_present: Iterable[str] | np.ndarray,
                  element_names: Sequence[str] | None) -> frozenset[str]:
    """Return the present elements as a frozenset of names.

    ``elements_present`` is either names (any iterable of str) or a boolean ndarray of
    shape (n_elements,) aligned with ``element_names`` (then required).
    """
    if isinstance(elements_present, np.ndarray) and elements_present.dtype == bool:
        if element_names is None or elements_present.shape != (len(element_names),):
            expected = ("element_names" if element_names is None
                        else f"shape ({len(element_names)},)")
            raise ValueError(f"a boolean elements_present needs {expected}, got shape "
                             f"{elements_present.shape}; pass a mask aligned with "
                             "element_names or a set of names")
        return frozenset(np.asarray(element_names, dtype=object)[elements_present].tolist())
    if isinstance(elements_present, str):
        raise ValueError(f"elements_present must be a collection of names, got the single "
                         f"string {elements_present!r}; wrap it in a set")
    names = frozenset(elements_present)
    if any(not isinstance(n, str) for n in names):
        raise ValueError(f"elements_present must hold element names (str) or be a boolean "
                         f"ndarray, got {sorted(map(repr, names))}")
    if element_names is not None and not names <= set(element_names):
        unknown = ", ".join(sorted(names - set(element_names)))
        raise ValueError(f"unknown element(s) {unknown} in elements_present; expected names "
                         f"from {', '.join(element_names)}")
    return names


def check_rule_names(rules: Sequence, element_names: Sequence[str] | None,
                     scene_names: Sequence[str]) -> None:
    """Raise ``ValueError`` when a rule names a scene (or element) outside the vocabularies.

    ``rules`` are :class:`rules.association.Rule` objects (duck-typed: ``antecedent``, ``scene``).
    """
    scenes = set(scene_names)
    bad_scenes = sorted({r.scene for r in rules} - scenes)
    if bad_scenes:
        raise ValueError(f"rules predict unknown scene(s) {', '.join(bad_scenes)}; expected "
                         f"scenes from {', '.join(scene_names)} (were the rules mined with "
                         "another taxonomy?)")
    if element_names is not None:
        bad = sorted(set().union(*(r.antecedent for r in rules)) - set(element_names))
        if bad:
            raise ValueError(f"rules use unknown element(s) {', '.join(bad)}; expected elements "
                             f"from {', '.join(element_names)}")
