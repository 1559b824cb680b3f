"""The estimator machinery that :mod:`segmentation`, :mod:`mrf`, :mod:`rules` and the
pipeline's calibrator share: scikit-learn's conventions without importing scikit-learn.

scikit-learn's ``BaseEstimator`` brings ``scipy.stats`` and pandas with it, over a second
of start-up for every ``hybrid`` command. This package keeps the same contract in a few
lines of plain Python:

- parameters are the keyword arguments of ``__init__``, stored unchanged under their own
  names; :meth:`BaseEstimator.get_params` / :meth:`~BaseEstimator.set_params` read and
  write them (``deep`` and ``outer__inner`` names for nested estimators), so
  :func:`sklearn.base.clone`, ``GridSearchCV`` and friends accept the estimators;
- ``repr`` lists the parameters that differ from their defaults; scikit-learn's default
  tags are there for its tools that read them;
- fitted attributes end in ``_``; reading one before ``fit`` raises
  :class:`NotFittedError` (a ``ValueError`` and an ``AttributeError``, as scikit-learn's);
- :func:`check_param` checks a scalar parameter with scikit-learn's ``check_scalar``
  messages, refusing bools and non-finite reals as well.

Depends on numpy only.

>>> from estimator_base import BaseEstimator
>>> class Smoother(BaseEstimator):
...     def __init__(self, *, lam=1.0, method="expansion"):
...         self.lam, self.method = lam, method
>>> Smoother(lam=2.0)
Smoother(lam=2.0)
>>> Smoother().set_params(lam=0.5).get_params()
{'lam': 0.5, 'method': 'expansion'}
"""

from __future__ import annotations

import inspect
import numbers
from typing import Any

import numpy as np

__all__ = ["BaseEstimator", "NotFittedError", "check_param"]


class NotFittedError(ValueError, AttributeError):
    """A fitted attribute (a name ending in ``_``) was read before ``fit``.

    Both a ``ValueError`` and an ``AttributeError``, like
    :class:`sklearn.exceptions.NotFittedError`, so ``hasattr`` answers False.
    """


class BaseEstimator:
    """Parameters from ``__init__``, ``get_params`` / ``set_params``, a short ``repr``
    and a :class:`NotFittedError` for fitted attributes read before ``fit``.

    Subclasses take every parameter as a keyword of ``__init__`` and store it unchanged
    as an attribute of the same name (validation belongs in ``fit``), as scikit-learn
    asks of its estimators.
    """

    @classmethod
    def _get_param_names(cls) -> list[str]:
        """The parameter names of ``__init__``, sorted."""
        if cls.__init__ is object.__init__:
            return []
        names = []
        for parameter in inspect.signature(cls.__init__).parameters.values():
            if parameter.name == "self" or parameter.kind == parameter.VAR_KEYWORD:
                continue
            if parameter.kind == parameter.VAR_POSITIONAL:
                raise RuntimeError(f"{cls.__name__}.__init__ takes *args; estimators "
                                   "name every parameter")
            names.append(parameter.name)
        return sorted(names)

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The parameters as a dict; with ``deep``, also those of nested estimators, as
        ``outer__inner``."""
        params: dict[str, Any] = {}
        for name in self._get_param_names():
            value = getattr(self, name)
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                params.update((f"{name}__{key}", inner)
                              for key, inner in value.get_params().items())
            params[name] = value
        return params

    def set_params(self, **params: Any) -> BaseEstimator:
        """Set parameters (``outer__inner`` for a nested estimator's) and return self.

        Raises
        ------
        ValueError
            A name that is not a parameter.
        """
        valid = self._get_param_names()
        nested: dict[str, dict[str, Any]] = {}
        for key, value in params.items():
            name, nested_key, inner = key.partition("__")
            if name not in valid:
                raise ValueError(f"Invalid parameter {name!r} for estimator "
                                 f"{type(self).__name__}; valid parameters are {valid}")
            if nested_key:
                nested.setdefault(name, {})[inner] = value
            else:
                setattr(self, name, value)
        for name, inner_params in nested.items():
            inner = getattr(self, name)
            if not hasattr(inner, "set_params"):
                key = f"{name}__{next(iter(inner_params))}"
                raise ValueError(f"Invalid parameter {key!r} for estimator "
                                 f"{type(self).__name__}: {name} is not an estimator")
            inner.set_params(**inner_params)
        return self

    def __repr__(self) -> str:
        defaults = {name: parameter.default for name, parameter
                    in inspect.signature(type(self).__init__).parameters.items()}
        # repr, not ==, compares: parameters may be arrays, NaN or other estimators
        changed = [f"{name}={value!r}" for name, value in self.get_params(deep=False).items()
                   if repr(value) != repr(defaults.get(name, inspect.Parameter.empty))]
        return f"{type(self).__name__}({', '.join(changed)})"

    def __sklearn_tags__(self) -> Any:
        """scikit-learn's default estimator tags (read by its ``check_is_fitted``,
        pipelines and searches, from scikit-learn 1.6 on)."""
        # only scikit-learn calls this, so importing it here costs nothing more
        from sklearn.utils import Tags, TargetTags

        return Tags(estimator_type=None, target_tags=TargetTags(required=False))

    def __getattr__(self, name: str) -> Any:
        # reached only when normal lookup fails: a fitted attribute read before fit
        if name.endswith("_") and not name.startswith("_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet, so it has "
                                 f"no {name}; call fit first")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


#: Names of the number types in messages.
_TYPE_NAMES = {numbers.Integral: "int", numbers.Real: "float"}
#: include_boundaries -> (lower bound allowed, upper bound allowed)
_BOUNDS = {"both": (True, True), "left": (True, False), "right": (False, True),
           "neither": (False, False)}


def check_param(value: object, name: str, target_type: type, *, min_val: float | None = None,
                max_val: float | None = None, include_boundaries: str = "both") -> int | float:
    """A scalar parameter, checked: its type, its bounds, and no bool, NaN or infinity.

    The messages are those of :func:`sklearn.utils.check_scalar`.

    Parameters
    ----------
    value : object
        The value given.
    name : str
        The parameter's name, for messages.
    target_type : {numbers.Integral, numbers.Real}
        Expected type.
    min_val, max_val : float, optional
        Bounds.
    include_boundaries : {"both", "left", "right", "neither"}, default="both"
        Which bounds are allowed values.

    Returns
    -------
    int or float
        ``value`` as a Python ``int`` (Integral) or ``float`` (Real).

    Raises
    ------
    TypeError
        ``value`` is not of ``target_type`` (or is a bool).
    ValueError
        ``value`` is out of bounds, NaN or infinite.

    Examples
    --------
    >>> check_param(7, "theta_deg", numbers.Real, min_val=0, max_val=90)
    7.0
    >>> check_param(120, "theta_deg", numbers.Real, min_val=0, max_val=90)
    Traceback (most recent call last):
    ...
    ValueError: theta_deg == 120, must be <= 90.
    >>> check_param(0, "floor", numbers.Real, min_val=0, max_val=1, include_boundaries="right")
    Traceback (most recent call last):
    ...
    ValueError: floor == 0, must be > 0.
    """
    if include_boundaries not in _BOUNDS:
        raise ValueError(f"include_boundaries must be one of {sorted(_BOUNDS)}, "
                         f"got {include_boundaries!r}")
    type_name = _TYPE_NAMES.get(target_type, getattr(target_type, "__qualname__", target_type))
    if isinstance(value, bool | np.bool_) or not isinstance(value, target_type):
        raise TypeError(f"{name} must be an instance of {type_name}, "
                        f"not {type(value).__qualname__}.")
    low_allowed, high_allowed = _BOUNDS[include_boundaries]
    if min_val is not None and (value < min_val or (value == min_val and not low_allowed)):
        raise ValueError(f"{name} == {value}, must be {'>=' if low_allowed else '>'} {min_val}.")
    if max_val is not None and (value > max_val or (value == max_val and not high_allowed)):
        raise ValueError(f"{name} == {value}, must be {'<=' if high_allowed else '<'} {max_val}.")
    if target_type is numbers.Integral:
        return int(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} == {value}, must be a finite number.")
    return float(value)
