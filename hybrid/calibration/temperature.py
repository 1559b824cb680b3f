"""Temperature scaling of probabilities (Guo et al., ICML 2017), on log-probabilities.

The pipeline caches the model's averaged softmax outputs, not its logits, so the
temperature acts on log-probabilities: ``p_T(c) ∝ exp(log p(c) / T)``, i.e. ``p^(1/T)``
renormalised. For a single softmax this is exactly logit scaling (the log-normaliser is
a constant per row); for the vote average it is the same one-parameter family applied
to the averaged distribution. ``T > 1`` softens over-confident probabilities, ``T < 1``
sharpens them; the argmax never changes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import logsumexp

#: Smallest probability taken to the log in the NLL (a zero probability of the true class
#: costs -log(1e-30) = 69 instead of infinity).
_TINY = 1e-30
#: Search interval of :func:`fit_temperature`.
TEMPERATURE_BOUNDS = (0.05, 20.0)


def apply_temperature(probs: ArrayLike, temperature: float) -> np.ndarray:
    """Scale probabilities by a temperature: ``softmax(log p / T)`` along the last axis.

    Parameters
    ----------
    probs : array-like of shape (..., n_classes), float in [0, 1]
        Probability rows (class per point, or scene).
    temperature : float > 0
        1 returns ``probs`` unchanged (as an array of its own dtype).

    Returns
    -------
    ndarray of the shape and (floating) dtype of ``probs``; rows sum to 1.

    Examples
    --------
    >>> apply_temperature([0.8, 0.2], 2.0).round(4)   # sqrt, renormalised: 2/3, 1/3
    array([0.6667, 0.3333])
    """
    probs = np.asarray(probs)
    if not probs.dtype.kind == "f":
        probs = probs.astype(np.float64)
    if not (np.isfinite(temperature) and temperature > 0):
        raise ValueError(f"temperature must be a finite number > 0, got {temperature!r}")
    if temperature == 1.0:
        return probs
    # float32 rows are scaled in float32 (rounding 1e-7 of a probability; a float64
    # pass over a million rows costs five times as long)
    work = probs.dtype.type if probs.dtype.itemsize >= 8 else np.float32
    with np.errstate(divide="ignore"):  # log 0 = -inf: a zero stays a zero
        log_p = np.log(probs, dtype=work)
    log_p /= work(temperature)
    top = log_p.max(axis=-1, keepdims=True)
    log_p -= np.where(np.isfinite(top), top, 0.0).astype(work)
    np.exp(log_p, out=log_p)
    total = log_p.sum(axis=-1, keepdims=True)
    # an all-zero row stays all zero
    return np.divide(log_p, total, out=np.zeros_like(log_p),
                     where=total > 0).astype(probs.dtype, copy=False)


def temperature_nll(probs: ArrayLike, labels: ArrayLike, temperature: float) -> float:
    """Mean negative log-likelihood of ``labels`` under ``apply_temperature(probs, T)``.

    ``probs`` (n, n_classes) and ``labels`` (n,) as for :func:`fit_temperature`.
    """
    log_p, labels = _log_probs(probs, labels)
    return _nll(log_p, labels, temperature)


def fit_temperature(probs: ArrayLike, labels: ArrayLike,
                    bounds: tuple[float, float] = TEMPERATURE_BOUNDS) -> float:
    """The temperature that minimises the NLL of ``labels`` (bounded search on log T).

    Parameters
    ----------
    probs : array-like of shape (n_samples, n_classes), float in [0, 1]
    labels : array-like of shape (n_samples,), int in [0, n_classes)
    bounds : (float, float), default=(0.05, 20)
        Search interval of T.

    Returns
    -------
    float
        The fitted T (1.0 when there are no samples).

    Raises
    ------
    ValueError
        On mismatched shapes or labels outside ``[0, n_classes)``.
    """
    log_p, labels = _log_probs(probs, labels)
    if not labels.size:
        return 1.0
    lo, hi = bounds
    # loaded here: labeling applies temperatures and never needs scipy's optimisers
    from scipy.optimize import minimize_scalar

    found = minimize_scalar(lambda t: _nll(log_p, labels, float(np.exp(t))), method="bounded",
                            bounds=(np.log(lo), np.log(hi)), options={"xatol": 1e-4})
    return float(np.exp(found.x))


def _log_probs(probs: ArrayLike, labels: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    probs = np.asarray(probs, dtype=np.float64)
    labels = np.asarray(labels)
    if probs.ndim != 2 or labels.ndim != 1 or probs.shape[0] != labels.shape[0]:
        raise ValueError(f"probs must have shape (n_samples, n_classes) and labels "
                         f"(n_samples,), got {probs.shape} and {labels.shape}")
    if labels.size and (labels.dtype.kind not in "iu" or labels.min() < 0
                        or labels.max() >= probs.shape[1]):
        raise ValueError(f"labels must be class indices in [0, {probs.shape[1]}), got "
                         f"{labels.dtype} values in [{labels.min()}, {labels.max()}]")
    return np.log(np.maximum(probs, _TINY)), labels.astype(np.int64)


def _nll(log_p: np.ndarray, labels: np.ndarray, temperature: float) -> float:
    scaled = log_p / temperature
    picked = scaled[np.arange(len(labels)), labels]
    return float(np.mean(logsumexp(scaled, axis=1) - picked))
