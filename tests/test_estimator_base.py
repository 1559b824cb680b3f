"""`estimator_base` against scikit-learn itself: the same parameter checks and messages as
``check_scalar``, ``get_params`` / ``set_params`` with nested estimators, a ``repr`` of the
changed parameters, and scikit-learn's ``clone`` and search tools accepting the result."""

from __future__ import annotations

import math
import numbers

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils import check_scalar

from estimator_base import BaseEstimator, NotFittedError, check_param


class Inner(BaseEstimator):
    def __init__(self, *, radius=0.5, name="ball"):
        self.radius, self.name = radius, name


class Outer(BaseEstimator):
    def __init__(self, *, inner=None, lam=1.0, weights=None, tol=math.nan):
        self.inner, self.lam, self.weights, self.tol = inner, lam, weights, tol

    def fit(self, x):
        self.mean_ = float(np.mean(x))
        return self


VALUES = [0, 1, 5, 7.5, 90, 90.0, 120, -1, -0.5, 1e-9, 2**40]
BOUNDS = [(0, 90), (0, None), (None, 90), (0, 1), (1, 5)]


#: (low, high, include_boundaries), without the one-sided rules check_scalar refuses when
#: that bound is missing
CASES = [(low, high, include) for low, high in BOUNDS
         for include in ("both", "left", "right", "neither")
         if (include, low) != ("left", None) and (include, high) != ("right", None)]


@pytest.mark.parametrize("low, high, include", CASES)
@pytest.mark.parametrize("kind", [numbers.Real, numbers.Integral])
def test_check_param_agrees_with_check_scalar(kind, low, high, include):
    for value in VALUES:
        try:
            expected = check_scalar(value, "x", kind, min_val=low, max_val=high,
                                    include_boundaries=include)
        except (TypeError, ValueError) as error:
            with pytest.raises(type(error)) as ours:
                check_param(value, "x", kind, min_val=low, max_val=high,
                            include_boundaries=include)
            assert str(ours.value) == str(error), value
        else:
            got = check_param(value, "x", kind, min_val=low, max_val=high,
                              include_boundaries=include)
            assert got == expected and type(got) is (int if kind is numbers.Integral else float)


@pytest.mark.parametrize("value, error, message", [
    (True, TypeError, "x must be an instance of float, not bool."),
    (np.bool_(False), TypeError, "x must be an instance of float, not bool."),
    ("3", TypeError, "x must be an instance of float, not str."),
    (math.nan, ValueError, "x == nan, must be a finite number."),
    (math.inf, ValueError, "x == inf, must be a finite number."),
])
def test_check_param_refuses_what_check_scalar_lets_through(value, error, message):
    with pytest.raises(error) as raised:
        check_param(value, "x", numbers.Real)
    assert str(raised.value) == message


def test_check_param_returns_python_numbers():
    assert type(check_param(np.int64(3), "k", numbers.Integral, min_val=1)) is int
    assert type(check_param(np.float32(0.25), "eta", numbers.Real)) is float
    with pytest.raises(TypeError, match="k must be an instance of int, not float"):
        check_param(3.0, "k", numbers.Integral)
    with pytest.raises(ValueError, match="include_boundaries must be one of"):
        check_param(1, "k", numbers.Integral, include_boundaries="open")


def test_get_params_shallow_and_deep():
    outer = Outer(inner=Inner(radius=0.8), lam=2.0)
    assert outer.get_params(deep=False) == {"inner": outer.inner, "lam": 2.0, "tol": outer.tol,
                                            "weights": None}
    deep = outer.get_params()
    assert deep["inner__radius"] == 0.8 and deep["inner__name"] == "ball"
    assert set(deep) == {"inner", "inner__name", "inner__radius", "lam", "tol", "weights"}


def test_set_params_sets_nested_and_refuses_unknown():
    outer = Outer(inner=Inner())
    assert outer.set_params(lam=3.0, inner__radius=0.2) is outer
    assert outer.lam == 3.0 and outer.inner.radius == 0.2
    with pytest.raises(ValueError, match=r"Invalid parameter 'colour' for estimator Outer; "
                                         r"valid parameters are \['inner', 'lam', 'tol', "
                                         r"'weights'\]"):
        outer.set_params(colour=1)
    with pytest.raises(ValueError, match="Invalid parameter 'depth' for estimator Inner"):
        outer.set_params(inner__depth=2)
    assert outer.set_params() is outer
    with pytest.raises(ValueError, match="Invalid parameter 'lam__depth' .*lam is not an estimator"):
        outer.set_params(lam__depth=2)


def test_repr_lists_changed_parameters_only():
    assert repr(Outer()) == "Outer()"  # NaN default: repr, not ==, compares
    assert repr(Outer(lam=2.0, inner=Inner(name="cube"))) == \
        "Outer(inner=Inner(name='cube'), lam=2.0)"
    assert repr(Outer(weights=np.array([1.0, 2.0]))) == "Outer(weights=array([1., 2.]))"


def test_init_with_varargs_is_refused():
    class Loose(BaseEstimator):
        def __init__(self, *values):
            self.values = values

    with pytest.raises(RuntimeError, match="takes \\*args"):
        Loose(1, 2).get_params()


def test_scikit_learn_clone_and_grid_search_accept_the_estimators():
    from sklearn.model_selection import ParameterGrid

    outer = Outer(inner=Inner(radius=0.3), lam=0.5).fit([1.0, 3.0])
    copy = clone(outer)
    assert copy is not outer and copy.inner is not outer.inner
    assert copy.get_params(deep=False).keys() == outer.get_params(deep=False).keys()
    assert copy.inner.radius == 0.3 and not hasattr(copy, "mean_")  # parameters, not state
    fitted = [clone(outer).set_params(**p).fit([p["lam"]]).mean_
              for p in ParameterGrid({"lam": [1.0, 2.0], "inner__radius": [0.1]})]
    assert fitted == [1.0, 2.0]


def test_fitted_attribute_before_fit():
    outer = Outer()
    with pytest.raises(NotFittedError, match="this Outer is not fitted yet, so it has no mean_"):
        outer.mean_  # noqa: B018
    assert isinstance(NotFittedError("x"), ValueError | AttributeError)
    with pytest.raises(AttributeError, match="'Outer' object has no attribute '_private'"):
        outer._private  # noqa: B018
    assert outer.fit([2.0, 4.0]).mean_ == 3.0


def test_scikit_learn_check_is_fitted_reads_the_tags():
    from sklearn.exceptions import NotFittedError as SklearnNotFittedError
    from sklearn.utils import get_tags
    from sklearn.utils.validation import check_is_fitted

    outer = Outer()
    assert get_tags(outer).requires_fit and not get_tags(outer).target_tags.required
    with pytest.raises(SklearnNotFittedError):
        check_is_fitted(outer)
    check_is_fitted(outer.fit([1.0]))


def test_the_estimators_load_no_scikit_learn_torch_or_hybrid(modules_loaded_by):
    code = "import estimator_base, segmentation.estimator, mrf, rules.miner"
    assert modules_loaded_by(code, ("sklearn", "torch", "hybrid", "pandas", "mlxtend")) == []
