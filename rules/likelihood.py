"""Scene correction by the likelihood of the detected elements, an option beside
[Dual-task]'s rule scoring (:mod:`rules.correction`).

The rules take an element as present or absent for certain, so one stray label (a few
hundred points of ``bed`` in an office) can fire a rule of the wrong scene, and an
element the labels miss never counts. Here each scene ``s`` has, per element ``e``, the
rate ``r[s, e]`` at which ``e`` is *detected* (at least a fraction of the points of the
pipeline's own labels, :func:`detected`) in rooms of scene ``s``, measured on labeled rooms through the
same model and pipeline, so the rates hold the detection's misses and stray labels. With
``x_e`` = 1 for a detected element, the corrected scene maximises

    log p(s) + w · Σ_e [x_e log r[s, e] + (1 − x_e) log(1 − r[s, e])]

over all scenes: naive Bayes with the model's (calibrated) scene probabilities as the
prior. The weight ``w`` in (0, 1] tempers the independence assumption (elements of one
room are not independent given its scene); ``w`` = 0 gives the model's answer. Rates are
smoothed, ``(detected + a) / (rooms + 2a)``, so no element is impossible in any scene, and
a scene without fitted rooms has rates 0.5 (no evidence either way).
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import BaseEstimator, check_param
from rules._validation import check_names, check_present, check_scene_labels, check_scene_probs
from rules.correction import Correction

#: Elements named in an explanation, at most.
_EXPLAINED = 3


def detected(element_counts: ArrayLike, min_fraction: float) -> np.ndarray:
    """Which elements the likelihood scoring counts as detected: those with at least
    ``min_fraction`` of the cloud's points (and at least one point).

    A fraction, unlike the rules' point count, means the same at every density, so rates
    measured on 20k-point rooms hold for a 1M-point scan.

    Parameters
    ----------
    element_counts : array-like of shape (n_elements,) or (n_rooms, n_elements)
        Points per element class.
    min_fraction : float in [0, 1]

    Returns
    -------
    ndarray of bool, the shape of ``element_counts``

    Examples
    --------
    >>> detected([100, 3, 0, 897], 0.01).tolist()
    [True, False, False, True]
    """
    counts = np.asarray(element_counts)
    if counts.ndim not in (1, 2) or (counts.size and counts.min() < 0):
        raise ValueError(f"element_counts must be non-negative counts of shape (n_elements,) "
                         f"or (n_rooms, n_elements), got shape {counts.shape}")
    fraction = check_param(min_fraction, "min_fraction", numbers.Real, min_val=0, max_val=1)
    return (counts > 0) & (counts >= fraction * counts.sum(axis=-1, keepdims=True))


class SceneLikelihood(BaseEstimator):
    """Detection rates of the elements per scene, and the scene they make most likely.

    Parameters
    ----------
    weight : float in [0, 1], default=0.5
        Exponent ``w`` of the element likelihood (0: the model's scene stands).
    smoothing : float > 0, default=1.0
        Additive smoothing ``a`` of the rates.

    Attributes
    ----------
    detection_rates_ : ndarray of shape (n_scenes, n_elements), float64
        ``r[s, e]``, each in (0, 1).
    element_names_, scene_names_ : tuple of str
    n_samples_ : ndarray of shape (n_scenes,), int64
        Rooms of each scene behind the rates (0 when built with :meth:`from_rates`).

    Examples
    --------
    >>> present = np.array([[1, 0], [1, 0], [1, 1], [0, 1]], bool)
    >>> model = SceneLikelihood(weight=1.0).fit(present, [0, 0, 1, 1], ["bed", "board"],
    ...                                         ["bedroom", "office"])
    >>> model.detection_rates_.round(2).tolist()
    [[0.75, 0.25], [0.5, 0.75]]
    >>> model.correct([0.6, 0.4], {"board"}).scene
    'office'
    """

    def __init__(self, *, weight: float = 0.5, smoothing: float = 1.0) -> None:
        self.weight = weight
        self.smoothing = smoothing

    def _validate_params(self) -> dict[str, float]:
        """The parameters, checked (``fit``, ``predict`` and ``correct`` do it first).

        Raises
        ------
        ValueError, TypeError
            A weight outside [0, 1] or a smoothing <= 0.
        """
        return {"weight": float(check_param(self.weight, "weight", numbers.Real, min_val=0,
                                            max_val=1)),
                "smoothing": float(check_param(self.smoothing, "smoothing", numbers.Real,
                                               min_val=0, include_boundaries="right"))}

    def fit(self, present: ArrayLike, scene_labels: ArrayLike, element_names: Sequence[str],
            scene_names: Sequence[str]) -> SceneLikelihood:
        """Count how often each element is detected in the rooms of each scene.

        Parameters
        ----------
        present : array-like of shape (n_rooms, n_elements), bool
            Whether each element is detected in each room's labels.
        scene_labels : array-like of shape (n_rooms,), int
            True scene of each room, in [0, len(scene_names)).
        element_names, scene_names : sequence of str

        Returns
        -------
        self
        """
        smoothing = self._validate_params()["smoothing"]
        element_names = check_names(element_names, "element_names")
        scene_names = check_names(scene_names, "scene_names")
        present = _check_present_matrix(present, len(element_names))
        labels = check_scene_labels(scene_labels, len(present), len(scene_names))
        one_hot = np.eye(len(scene_names), dtype=np.float64)[labels]  # (rooms, scenes)
        detected = one_hot.T @ present  # (scenes, elements)
        self.n_samples_ = np.bincount(labels, minlength=len(scene_names)).astype(np.int64)
        self.detection_rates_ = (detected + smoothing) / (self.n_samples_[:, None]
                                                          + 2 * smoothing)
        self.element_names_, self.scene_names_ = element_names, scene_names
        return self

    @classmethod
    def from_rates(cls, detection_rates: ArrayLike, element_names: Sequence[str],
                   scene_names: Sequence[str], *, weight: float = 0.5) -> SceneLikelihood:
        """A fitted model from stored rates (e.g. a calibration file's).

        Raises
        ------
        ValueError
            Rates of another shape than (scenes, elements), or not inside (0, 1).
        """
        model = cls(weight=weight)
        model._validate_params()
        element_names = check_names(element_names, "element_names")
        scene_names = check_names(scene_names, "scene_names")
        rates = np.asarray(detection_rates, dtype=np.float64)
        if rates.shape != (len(scene_names), len(element_names)):
            raise ValueError(f"detection_rates must have shape ({len(scene_names)}, "
                             f"{len(element_names)}) (scenes, elements), got {rates.shape}")
        if not ((rates > 0) & (rates < 1)).all():
            raise ValueError("detection_rates must lie strictly between 0 and 1")
        model.detection_rates_, model.n_samples_ = rates, np.zeros(len(scene_names), np.int64)
        model.element_names_, model.scene_names_ = element_names, scene_names
        return model

    def log_likelihood(self, present: ArrayLike) -> np.ndarray:
        """``Σ_e [x_e log r[s, e] + (1 − x_e) log(1 − r[s, e])]``, unweighted.

        Parameters
        ----------
        present : array-like of shape (n_rooms, n_elements), bool

        Returns
        -------
        ndarray of shape (n_rooms, n_scenes), float64
        """
        present = _check_present_matrix(present, len(self.element_names_))
        rates = self.detection_rates_
        return present @ np.log(rates).T + (1.0 - present) @ np.log1p(-rates).T

    def predict_proba(self, scene_probs: ArrayLike, present: ArrayLike) -> np.ndarray:
        """The corrected scene probabilities (the posterior of :meth:`correct`).

        Parameters
        ----------
        scene_probs : array-like of shape (n_rooms, n_scenes)
            The model's scene probabilities.
        present : array-like of shape (n_rooms, n_elements), bool

        Returns
        -------
        ndarray of shape (n_rooms, n_scenes), float64, rows summing to 1
        """
        return _softmax(self._scores(scene_probs, present))

    def _scores(self, scene_probs: ArrayLike, present: ArrayLike) -> np.ndarray:
        weight = self._validate_params()["weight"]
        probs = np.asarray(scene_probs, dtype=np.float64)
        if probs.ndim != 2 or probs.shape[1] != len(self.scene_names_):
            raise ValueError(f"scene_probs must have shape (n_rooms, {len(self.scene_names_)}), "
                             f"got {probs.shape}")
        return _log_prior(probs) + weight * self.log_likelihood(present)

    def predict(self, scene_probs: ArrayLike, present: ArrayLike) -> np.ndarray:
        """The corrected scene of each room.

        Parameters
        ----------
        scene_probs : array-like of shape (n_rooms, n_scenes)
            The model's scene probabilities.
        present : array-like of shape (n_rooms, n_elements), bool

        Returns
        -------
        ndarray of shape (n_rooms,), int64
            Scene indices; the model's argmax where no other scene scores higher.
        """
        scores = self._scores(scene_probs, present)
        return _argmax_keeping(scores, np.asarray(scene_probs).argmax(axis=1))

    def correct(self, scene_probs: ArrayLike,
                elements_present: Iterable[str] | np.ndarray) -> Correction:
        """The corrected scene of one room, with a one-line explanation.

        Parameters
        ----------
        scene_probs : array-like of shape (n_scenes,)
            The model's scene probabilities, aligned with ``scene_names_``.
        elements_present : set of str, or ndarray of shape (n_elements,), bool
            Elements detected in the room's labels.

        Returns
        -------
        Correction
            ``scoring="likelihood"``; ``candidates`` are the scenes by decreasing
            posterior, ``posterior`` their probabilities in ``scene_names_`` order,
            ``margin`` the model's own top-2 gap; no rules fire.
        """
        weight = self._validate_params()["weight"]
        probs = check_scene_probs(scene_probs, len(self.scene_names_)).astype(np.float64)
        present = check_present(elements_present, self.element_names_)
        mask = np.isin(self.element_names_, sorted(present))
        rates = self.detection_rates_
        per_element = np.where(mask, np.log(rates), np.log1p(-rates))  # (scenes, elements)
        scores = _log_prior(probs[None])[0] + weight * per_element.sum(axis=1)
        order = np.argsort(-probs, kind="stable")
        top = int(order[0])
        chosen = int(_argmax_keeping(scores[None], np.array([top]))[0])
        posterior = _softmax(scores)
        names = self.scene_names_
        margin = float(probs[order[0]] - probs[order[1]]) if len(order) > 1 else float("inf")
        # the scene the decision was against: the model's when it changed, else the best
        # of the others
        others = np.where(np.arange(len(names)) == top, -np.inf, scores)
        loser = top if chosen != top or len(names) == 1 else int(np.argmax(others))
        explanation = _explain(names, top, chosen, loser, probs, posterior,
                               per_element[chosen] - per_element[loser], mask,
                               self.element_names_, weight)
        candidates = tuple(names[i] for i in np.argsort(-posterior, kind="stable"))
        return Correction(names[chosen], names[top], chosen != top, candidates, (), (),
                          explanation, 0.0, margin, scoring="likelihood",
                          posterior=tuple(float(p) for p in posterior))


def _check_present_matrix(present: ArrayLike, n_elements: int) -> np.ndarray:
    array = np.asarray(present)
    if array.ndim != 2 or array.shape[1] != n_elements:
        raise ValueError(f"present must have shape (n_rooms, {n_elements}), got {array.shape}")
    if array.dtype != bool and not np.isin(array, (0, 1)).all():
        raise ValueError("present must hold booleans (or 0/1)")
    return array.astype(np.float64)


def _log_prior(probs: np.ndarray) -> np.ndarray:
    # a scene the model rules out stays possible, as after temperature scaling
    return np.log(np.clip(probs, 1e-12, None))


def _softmax(scores: np.ndarray) -> np.ndarray:
    """Probabilities from log-scores along the last axis."""
    exp = np.exp(scores - scores.max(axis=-1, keepdims=True))
    return exp / exp.sum(axis=-1, keepdims=True)


def _argmax_keeping(scores: np.ndarray, model: np.ndarray) -> np.ndarray:
    """Row-wise argmax of ``scores``, the model's scene where it ties the best."""
    best = scores.argmax(axis=1)
    rows = np.arange(len(scores))
    keep = scores[rows, model] >= scores[rows, best]
    return np.where(keep, model, best).astype(np.int64)


def _explain(names: tuple[str, ...], top: int, chosen: int, loser: int, probs: np.ndarray,
             posterior: np.ndarray, log_ratio: np.ndarray, mask: np.ndarray,
             element_names: tuple[str, ...], weight: float) -> str:
    """One line: the decision, and the elements that weighed most for it.

    ``log_ratio``: per element, the log-likelihood of the chosen scene minus the loser's.
    """
    if weight == 0:
        return f"{names[top]} kept: the element likelihood is off (w=0)"
    if chosen == loser:
        return f"{names[top]} kept: the only scene"
    strongest = [i for i in np.argsort(-log_ratio, kind="stable")[:_EXPLAINED] if log_ratio[i] > 0]
    evidence = ", ".join(f"{element_names[i]} {'seen' if mask[i] else 'not seen'} "
                         f"(×{np.exp(log_ratio[i]):.1f})" for i in strongest)
    odds = (f"posterior {posterior[chosen]:.2f} against {names[loser]}'s "
            f"{posterior[loser]:.2f}; model {probs[chosen]:.2f} / {probs[loser]:.2f}, w={weight:g}")
    if chosen != top:
        return f"{names[top]} → {names[chosen]}: {evidence} ({odds})"
    return f"{names[top]} kept over {names[loser]}" + (f": {evidence}" if evidence else "") + f" ({odds})"
