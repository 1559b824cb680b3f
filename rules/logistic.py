"""Scene correction by a logistic model of the elements' shares of the points, an option
beside [Dual-task]'s rule scoring (:mod:`rules.correction`) and the detection likelihood
(:mod:`rules.likelihood`).

Rules and the likelihood see an element as present or absent. An office and a
conference room both have chairs and tables, a bedroom and a hospital room both have
beds; they differ in how much of the room these take (a row of fourteen chairs against
four, one meeting table against a restaurant's five). Here element ``e`` enters by the
log of its share of the labeled points, ``log(f_e + f0)`` (``f0`` = :data:`SHARE_FLOOR`, so
that an absent element is a finite value), and, when they are given, by its count of
objects ``n_e`` as ``log(1 + n_e)`` (e.g. :func:`segmentation.count_instances` of the
labeled segments). Each feature ``x_j`` is standardised over the fitted rooms
(``z_j``), and the corrected scene maximises

    a · log p(s) + b_s + Σ_j w[s, j] z_j

a multinomial logistic regression with the model's (calibrated) log-probabilities as one
more feature, of weight ``a``. It is fitted on labeled rooms through the same model and
pipeline, so that it learns the pipeline's own stray labels and misses, by L-BFGS on the
mean log-loss plus ``l2 / 2 · ||w||²``; ``a`` and ``b`` carry a vanishing penalty only,
so a large ``l2`` leaves a re-weighted model. Its posterior is a calibrated scene
probability on the rooms it was fitted on.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from estimator_base import BaseEstimator, check_param
from rules._validation import check_names, check_scene_labels, check_scene_probs
from rules.correction import Correction
from rules.likelihood import _log_prior, _softmax

#: Added to every share before the log: 0.1 % of the points, about the smallest share a
#: detected element has.
SHARE_FLOOR = 1e-3

#: Penalty of the prior weight and the intercepts: keeps a scene without fitted rooms finite.
_FREE_PENALTY = 1e-4

#: Elements named in an explanation, at most.
_EXPLAINED = 3


def log_shares(element_counts: ArrayLike) -> np.ndarray:
    """``log(f_e + f0)``, the log share of the points of every element.

    Parameters
    ----------
    element_counts : array-like of shape (n_elements,) or (n_rooms, n_elements)
        Points per element class; a room without points has every share 0.

    Returns
    -------
    ndarray of float64, the shape of ``element_counts``

    Examples
    --------
    >>> log_shares([750, 250, 0]).round(3).tolist()
    [-0.286, -1.382, -6.908]
    """
    counts = np.asarray(element_counts, dtype=np.float64)
    if counts.ndim not in (1, 2) or counts.shape[-1] == 0:
        raise ValueError(f"element_counts must have shape (n_elements,) or "
                         f"(n_rooms, n_elements), got shape {counts.shape}")
    if not np.isfinite(counts).all() or (counts.size and counts.min() < 0):
        raise ValueError("element_counts must be finite, non-negative point counts")
    total = counts.sum(axis=-1, keepdims=True)
    shares = np.divide(counts, total, out=np.zeros_like(counts), where=total > 0)
    return np.log(shares + SHARE_FLOOR)


def room_features(element_counts: ArrayLike,
                  instance_counts: ArrayLike | None = None) -> np.ndarray:
    """The logistic scoring's features of rooms: :func:`log_shares`, then
    ``log(1 + instances)`` per element when ``instance_counts`` is given.

    Parameters
    ----------
    element_counts : array-like of shape (n_rooms, n_elements)
    instance_counts : array-like of shape (n_rooms, n_elements), optional
        Objects per element class.

    Returns
    -------
    ndarray of shape (n_rooms, n_elements) or (n_rooms, 2 n_elements), float64
    """
    shares = log_shares(element_counts)
    if instance_counts is None:
        return shares
    instances = np.asarray(instance_counts, dtype=np.float64)
    if instances.shape != shares.shape:
        raise ValueError(f"instance_counts must have the shape of element_counts "
                         f"{shares.shape}, got {instances.shape}")
    if not np.isfinite(instances).all() or (instances.size and instances.min() < 0):
        raise ValueError("instance_counts must be finite, non-negative object counts")
    return np.concatenate([shares, np.log1p(instances)], axis=-1)


class SceneLogistic(BaseEstimator):
    """A multinomial logistic regression of the scene on the model's scene
    log-probabilities, the elements' log shares of the points and, optionally, their
    object counts.

    Parameters
    ----------
    l2 : float > 0, default=1.0
        Penalty ``l2 / 2 · ||w||²`` on the element weights (standardised shares), added to
        the mean log-loss; larger trusts the model more.
    max_iter : int >= 1, default=500
        L-BFGS iterations at most.

    Attributes
    ----------
    prior_weight_ : float
        ``a``, the weight of the model's log-probabilities.
    intercept_ : ndarray of shape (n_scenes,), float64
        ``b``.
    coef_ : ndarray of shape (n_scenes, n_features), float64
        ``w``, per standardised feature (:func:`room_features`: n_elements log shares,
        then n_elements object counts when fitted with them).
    feature_mean_, feature_scale_ : ndarray of shape (n_features,), float64
        The standardisation of the features (mean and standard deviation over the
        fitted rooms; 1 where a feature never varies).
    uses_instances_ : bool
        Fitted with object counts (then ``predict`` needs them too).
    element_names_, scene_names_ : tuple of str

    Examples
    --------
    >>> counts = [[50, 900, 50], [40, 920, 40], [300, 600, 100], [350, 550, 100]]
    >>> probs = [[0.6, 0.4], [0.5, 0.5], [0.6, 0.4], [0.5, 0.5]]
    >>> model = SceneLogistic(l2=0.1).fit(probs, counts, [0, 0, 1, 1],
    ...                                   ["chair", "floor", "table"], ["office", "conference"])
    >>> model.predict([[0.7, 0.3]], [[320, 580, 100]]).tolist()
    [1]
    """

    def __init__(self, *, l2: float = 1.0, max_iter: int = 500) -> None:
        self.l2 = l2
        self.max_iter = max_iter

    def _validate_params(self) -> dict[str, float]:
        """The parameters, checked (``fit`` does it first).

        Raises
        ------
        ValueError, TypeError
            An ``l2`` <= 0 or a ``max_iter`` < 1.
        """
        return {"l2": float(check_param(self.l2, "l2", numbers.Real, min_val=0,
                                        include_boundaries="right")),
                "max_iter": int(check_param(self.max_iter, "max_iter", numbers.Integral,
                                            min_val=1))}

    def fit(self, scene_probs: ArrayLike, element_counts: ArrayLike, scene_labels: ArrayLike,
            element_names: Sequence[str], scene_names: Sequence[str],
            instance_counts: ArrayLike | None = None) -> SceneLogistic:
        """Fit the weights on labeled rooms.

        Parameters
        ----------
        scene_probs : array-like of shape (n_rooms, n_scenes)
            The model's (calibrated) scene probabilities of each room.
        element_counts : array-like of shape (n_rooms, n_elements)
            Points per element class in each room's labels.
        scene_labels : array-like of shape (n_rooms,), int
            True scene of each room, in [0, len(scene_names)).
        element_names, scene_names : sequence of str
        instance_counts : array-like of shape (n_rooms, n_elements), optional
            Objects per element class in each room's labels.

        Returns
        -------
        self
        """
        from scipy.optimize import minimize  # scipy loads only when a model is fitted

        params = self._validate_params()
        element_names = check_names(element_names, "element_names")
        scene_names = check_names(scene_names, "scene_names")
        log_prior = _check_probs_matrix(scene_probs, len(scene_names))
        raw = _check_features(element_counts, instance_counts, len(log_prior),
                              len(element_names))
        labels = check_scene_labels(scene_labels, len(log_prior), len(scene_names))
        mean = raw.mean(axis=0)
        scale = raw.std(axis=0)
        scale = np.where(scale > 1e-12, scale, 1.0)
        features = (raw - mean) / scale
        n_rooms, n_scenes, n_features = len(labels), len(scene_names), raw.shape[1]
        one_hot = np.eye(n_scenes)[labels]

        def unpack(theta: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            return theta[0], theta[1:1 + n_scenes], theta[1 + n_scenes:].reshape(
                n_scenes, n_features)

        def loss_and_gradient(theta: np.ndarray) -> tuple[float, np.ndarray]:
            prior_weight, intercept, coef = unpack(theta)
            logits = prior_weight * log_prior + intercept + features @ coef.T
            logits -= logits.max(axis=1, keepdims=True)
            log_norm = np.log(np.exp(logits).sum(axis=1))
            loss = float((log_norm - (logits * one_hot).sum(axis=1)).mean())
            residual = (np.exp(logits - log_norm[:, None]) - one_hot) / n_rooms
            loss += 0.5 * (params["l2"] * (coef ** 2).sum()
                           + _FREE_PENALTY * (prior_weight ** 2 + (intercept ** 2).sum()))
            gradient = np.concatenate((
                [(residual * log_prior).sum() + _FREE_PENALTY * prior_weight],
                residual.sum(axis=0) + _FREE_PENALTY * intercept,
                (residual.T @ features + params["l2"] * coef).ravel()))
            return loss, gradient

        start = np.zeros(1 + n_scenes + n_scenes * n_features)
        start[0] = 1.0  # the model's own scene probabilities
        result = minimize(loss_and_gradient, start, jac=True, method="L-BFGS-B",
                          options={"maxiter": params["max_iter"]})
        prior_weight, intercept, coef = unpack(result.x)
        self.prior_weight_ = float(prior_weight)
        self.intercept_, self.coef_ = intercept.copy(), coef.copy()
        self.feature_mean_, self.feature_scale_ = mean, scale
        self.uses_instances_ = instance_counts is not None
        self.element_names_, self.scene_names_ = element_names, scene_names
        return self

    def to_dict(self) -> dict:
        """The fitted weights as plain data (a calibration file's ``rules.scene_logistic``)."""
        return {"prior_weight": self.prior_weight_, "intercept": self.intercept_.tolist(),
                "coef": self.coef_.tolist(), "feature_mean": self.feature_mean_.tolist(),
                "feature_scale": self.feature_scale_.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping, element_names: Sequence[str],
                  scene_names: Sequence[str]) -> SceneLogistic:
        """A fitted model from :meth:`to_dict`'s data.

        The width of ``coef`` says whether object counts are used: n_elements
        (shares only) or 2 n_elements (shares, then counts).

        Raises
        ------
        ValueError
            Missing keys, arrays of other shapes, non-finite values, or a scale that is
            not positive.
        """
        element_names = check_names(element_names, "element_names")
        scene_names = check_names(scene_names, "scene_names")
        keys = ("prior_weight", "intercept", "coef", "feature_mean", "feature_scale")
        if not isinstance(data, Mapping) or set(data) != set(keys):
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise ValueError(f"scene_logistic must be a mapping with the keys "
                             f"{', '.join(keys)}, got {got}")
        n_scenes, n_elements = len(scene_names), len(element_names)
        width = np.shape(data["coef"])[-1] if np.ndim(data["coef"]) == 2 else -1
        n_features = width if width in (n_elements, 2 * n_elements) else n_elements
        shapes = {"prior_weight": (), "intercept": (n_scenes,), "coef": (n_scenes, n_features),
                  "feature_mean": (n_features,), "feature_scale": (n_features,)}
        arrays = {}
        for key, shape in shapes.items():
            try:
                arrays[key] = np.asarray(data[key], dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"scene_logistic.{key} must hold numbers") from None
            if arrays[key].shape != shape or not np.isfinite(arrays[key]).all():
                raise ValueError(f"scene_logistic.{key} must be finite numbers of shape "
                                 f"{shape} (scenes, {n_elements} or {2 * n_elements} "
                                 f"features), got shape {arrays[key].shape}")
        if (arrays["feature_scale"] <= 0).any():
            raise ValueError("scene_logistic.feature_scale must be positive")
        model = cls()
        model.prior_weight_ = float(arrays["prior_weight"])
        model.intercept_, model.coef_ = arrays["intercept"], arrays["coef"]
        model.feature_mean_, model.feature_scale_ = arrays["feature_mean"], arrays["feature_scale"]
        model.uses_instances_ = n_features == 2 * n_elements
        model.element_names_, model.scene_names_ = element_names, scene_names
        return model

    def _terms(self, log_prior: np.ndarray, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The logits (rooms, scenes) and the per-feature terms (rooms, scenes, features)."""
        features = (raw - self.feature_mean_) / self.feature_scale_
        per_feature = self.coef_[None] * features[:, None, :]
        logits = self.prior_weight_ * log_prior + self.intercept_ + per_feature.sum(axis=2)
        return logits, per_feature

    def _features(self, element_counts: ArrayLike, instance_counts: ArrayLike | None,
                  n_rooms: int) -> np.ndarray:
        if self.uses_instances_ != (instance_counts is not None):
            raise ValueError("this model was fitted " + (
                "with instance_counts: pass them too" if self.uses_instances_
                else "without instance_counts: leave them out"))
        return _check_features(element_counts, instance_counts, n_rooms,
                               len(self.element_names_))

    def predict_proba(self, scene_probs: ArrayLike, element_counts: ArrayLike,
                      instance_counts: ArrayLike | None = None) -> np.ndarray:
        """The corrected scene probabilities.

        Parameters
        ----------
        scene_probs : array-like of shape (n_rooms, n_scenes)
        element_counts : array-like of shape (n_rooms, n_elements)
        instance_counts : array-like of shape (n_rooms, n_elements), optional
            Needed when, and only when, the model was fitted with them.

        Returns
        -------
        ndarray of shape (n_rooms, n_scenes), float64, rows summing to 1
        """
        log_prior = _check_probs_matrix(scene_probs, len(self.scene_names_))
        raw = self._features(element_counts, instance_counts, len(log_prior))
        return _softmax(self._terms(log_prior, raw)[0])

    def predict(self, scene_probs: ArrayLike, element_counts: ArrayLike,
                instance_counts: ArrayLike | None = None) -> np.ndarray:
        """The corrected scene of each room: ndarray of shape (n_rooms,), int64; the
        model's argmax where it ties the best."""
        posterior = self.predict_proba(scene_probs, element_counts, instance_counts)
        model = np.asarray(scene_probs, dtype=np.float64).argmax(axis=1)
        rows = np.arange(len(posterior))
        best = posterior.argmax(axis=1)
        return np.where(posterior[rows, model] >= posterior[rows, best], model,
                        best).astype(np.int64)

    def correct(self, scene_probs: ArrayLike, element_counts: ArrayLike,
                instance_counts: ArrayLike | None = None) -> Correction:
        """The corrected scene of one room, with a one-line explanation.

        Parameters
        ----------
        scene_probs : array-like of shape (n_scenes,)
            The model's scene probabilities, aligned with ``scene_names_``.
        element_counts : array-like of shape (n_elements,)
            Points per element class in the room's labels.
        instance_counts : array-like of shape (n_elements,), optional
            Objects per element class; needed when, and only when, the model was fitted
            with them.

        Returns
        -------
        Correction
            ``scoring="logistic"``; ``candidates`` are the scenes by decreasing posterior,
            ``posterior`` their probabilities in ``scene_names_`` order, ``margin`` the
            model's own top-2 gap; no rules fire.
        """
        probs = check_scene_probs(scene_probs, len(self.scene_names_))
        counts = np.asarray(element_counts, dtype=np.float64)
        if counts.shape != (len(self.element_names_),):
            raise ValueError(f"element_counts must have shape ({len(self.element_names_)},), "
                             f"got {counts.shape}")
        instances = None if instance_counts is None else np.asarray(instance_counts)[None]
        raw = self._features(counts[None], instances, 1)
        logits, per_feature = self._terms(_log_prior(probs[None]), raw)
        posterior, per_feature = _softmax(logits)[0], per_feature[0]
        order = np.argsort(-probs, kind="stable")
        top = int(order[0])
        best = int(np.argmax(posterior))
        chosen = top if posterior[top] >= posterior[best] else best
        names = self.scene_names_
        margin = float(probs[order[0]] - probs[order[1]]) if len(order) > 1 else float("inf")
        others = np.where(np.arange(len(names)) == top, -np.inf, posterior)
        loser = top if chosen != top or len(names) == 1 else int(np.argmax(others))
        log_prior = _log_prior(probs)
        explanation = _explain(names, top, chosen, loser, probs, posterior,
                               per_feature[chosen] - per_feature[loser],
                               _describe(raw[0], self.element_names_),
                               self.prior_weight_ * (log_prior[chosen] - log_prior[loser]),
                               float(self.intercept_[chosen] - self.intercept_[loser]))
        candidates = tuple(names[i] for i in np.argsort(-posterior, kind="stable"))
        return Correction(names[chosen], names[top], chosen != top, candidates, (), (),
                          explanation, 0.0, margin, scoring="logistic",
                          posterior=tuple(float(p) for p in posterior))


def _check_probs_matrix(scene_probs: ArrayLike, n_scenes: int) -> np.ndarray:
    """The log of (n_rooms, n_scenes) probabilities, checked."""
    probs = np.asarray(scene_probs, dtype=np.float64)
    if probs.ndim != 2 or probs.shape[1] != n_scenes or len(probs) == 0:
        raise ValueError(f"scene_probs must have shape (n_rooms, {n_scenes}) with at least one "
                         f"room, got {probs.shape}")
    if not np.isfinite(probs).all() or probs.min() < 0 or probs.max() > 1:
        raise ValueError("scene_probs must lie in [0, 1]")
    return _log_prior(probs)


def _check_features(element_counts: ArrayLike, instance_counts: ArrayLike | None,
                    n_rooms: int, n_elements: int) -> np.ndarray:
    counts = np.asarray(element_counts)
    if counts.shape != (n_rooms, n_elements):
        raise ValueError(f"element_counts must have shape ({n_rooms}, {n_elements}) "
                         f"(rooms, elements), got {counts.shape}")
    return room_features(counts, instance_counts)


def _describe(raw: np.ndarray, element_names: tuple[str, ...]) -> list[str]:
    """Each feature of one room in words."""
    n = len(element_names)
    shares = np.exp(raw[:n]) - SHARE_FLOOR
    words = [f"{name} {100 * share:.1f} % of the points"
             for name, share in zip(element_names, shares, strict=True)]
    if len(raw) > n:
        objects = np.rint(np.expm1(raw[n:])).astype(int)
        words += [f"{count} {name} object{'s' if count != 1 else ''}"
                  for name, count in zip(element_names, objects, strict=True)]
    return words




def _explain(names: tuple[str, ...], top: int, chosen: int, loser: int, probs: np.ndarray,
             posterior: np.ndarray, log_odds: np.ndarray, words: list[str],
             prior_term: float, bias_term: float) -> str:
    """One line: the decision, the features that weighed most for it, and the odds the
    model's log-probabilities and the scene intercepts give.

    ``log_odds``: per feature, its term for the chosen scene minus the loser's;
    ``prior_term``, ``bias_term``: the same for ``a · log p`` and ``b``.
    """
    if chosen == loser:
        return f"{names[top]} kept: the only scene"
    strongest = [i for i in np.argsort(-log_odds, kind="stable")[:_EXPLAINED] if log_odds[i] > 0]
    evidence = ", ".join(f"{words[i]} (×{np.exp(log_odds[i]):.1f})" for i in strongest)
    odds = (f"posterior {posterior[chosen]:.2f} against {names[loser]}'s "
            f"{posterior[loser]:.2f}; model {probs[chosen]:.2f} / {probs[loser]:.2f}, "
            f"model term ×{np.exp(prior_term):.2f}, scene bias ×{np.exp(bias_term):.2f}")
    if chosen != top:
        return f"{names[top]} → {names[chosen]}: {evidence} ({odds})"
    return (f"{names[top]} kept over {names[loser]}" + (f": {evidence}" if evidence else "")
            + f" ({odds})")
