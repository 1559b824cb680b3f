"""One contract for the five estimators of the classical packages and the pipeline's
Calibrator: scikit-learn's parameter machinery (through :mod:`estimator_base`, which
scikit-learn's own ``clone`` and ``check_is_fitted`` accept), keyword-only construction, ``fit``
returning ``self``, fitted attributes ending in ``_`` and a ``_validate_params`` that
checks before any work."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError as SklearnNotFittedError
from sklearn.utils.validation import check_is_fitted

import mrf
import rules
import segmentation
from estimator_base import NotFittedError
from hybrid.calibration import Calibrator


def _planes() -> np.ndarray:
    g = np.stack(np.meshgrid(np.arange(20.0), np.arange(20.0)), -1).reshape(-1, 2)
    return np.r_[np.c_[g, np.zeros(400)], np.c_[g[:, 0], np.zeros(400), g[:, 1] + 1]] * 0.05


_PROBS = np.array([[0.9, 0.1], [0.8, 0.2], [0.4, 0.6], [0.45, 0.55]])
_XYZ = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.12, 0, 0], [0.13, 0, 0]])

@functools.cache
def _calibration_data() -> tuple:
    # an untrained small dual-task model and one small room: fit's contract, not its values
    import torch

    from hybrid.data.synthetic import generate_room
    from hybrid.data.taxonomy import DEFAULT_TAXONOMY
    from hybrid.engine.features import InputSpec
    from hybrid.models.registry import build_model
    from hybrid.pipeline import HybridLabeler, PipelineConfig

    torch.manual_seed(0)
    spec = InputSpec()
    model = build_model({"type": "dual_task_pointnet2", "n_classes": 15, "n_scenes": 6,
                         "in_channels": spec.n_channels})
    model.input_spec, model.taxonomy = spec, DEFAULT_TAXONOMY
    config = PipelineConfig()
    config.inference.votes, config.inference.n_points = 1, 256
    return HybridLabeler(model, None, config=config), [generate_room("office", 1, points=1500)]


#: estimator, fit arguments (or a function giving them), a parameter to change and its new value, a bad value of a
#: parameter with the message it gives, and a fitted attribute.
CASES = {
    "RegionGrowing": (segmentation.RegionGrowing(use_color=False), (_planes(),),
                      ("theta_deg", 9.0), ("theta_deg", 120, "theta_deg == 120, must be <= 90"),
                      "segmentation_"),
    "SegmentMRF": (mrf.SegmentMRF(), (_PROBS, [0, 0, 1, 1], [[0, 1]], [[0, 0, 1.0]] * 2),
                   ("lam", 2.0), ("eta", 1.5, "eta == 1.5, must be <= 1"), "point_labels_"),
    "VoxelMRF": (mrf.VoxelMRF(voxel_size=0.1), (_PROBS, _XYZ), ("connectivity", 26),
                 ("voxel_size", -1.0, "voxel_size == -1.0, must be > 0"), "labels_"),
    "RuleMiner": (rules.RuleMiner(min_support=0.2),
                  ([[900, 0], [800, 0], [0, 700], [0, 600]], [0, 0, 1, 1], ["bed", "board"],
                   ["bedroom", "office"]),
                  ("max_len", 2), ("min_confidence", 2.0, "min_confidence == 2.0, must be <= 1"),
                  "rules_"),
    "SceneLikelihood": (rules.SceneLikelihood(),
                        ([[1, 0], [1, 0], [0, 1], [1, 1]], [0, 0, 1, 1], ["bed", "board"],
                         ["bedroom", "office"]),
                        ("weight", 0.25), ("smoothing", 0.0, "smoothing == 0.0, must be > 0"),
                        "detection_rates_"),
    "SceneLogistic": (rules.SceneLogistic(),
                      ([[0.6, 0.4], [0.5, 0.5], [0.3, 0.7], [0.4, 0.6]],
                       [[90, 10], [80, 20], [10, 90], [30, 70]], [0, 0, 1, 1], ["bed", "board"],
                       ["bedroom", "office"]),
                      ("l2", 0.1), ("max_iter", 0, "max_iter == 0, must be >= 1"), "coef_"),
    "Calibrator": (Calibrator(lams=(0.0, 1.0), etas=(0.0,), edge_weights=("uniform",),
                              unary_scales=("mean",), voxel_lams=(), deltas=()),
                   _calibration_data, ("deltas", (0.1,)),
                   ("etas", (1.5,), r"etas must hold numbers in \[0.0, 1.0\], got \[1.5\]"),
                   "mrf_"),
}


@pytest.fixture(params=list(CASES))
def case(request):
    estimator, args, change, bad, attribute = CASES[request.param]
    return clone(estimator), args() if callable(args) else args, change, bad, attribute


def test_clone_copies_the_parameters_not_the_object(case):
    estimator = case[0]
    copy = clone(estimator)
    assert copy is not estimator and type(copy) is type(estimator)
    assert copy.get_params() == estimator.get_params()


def test_get_set_round_trip(case):
    estimator, _, (name, value), _, _ = case
    before = estimator.get_params()
    assert estimator.set_params(**{name: value}) is estimator
    assert estimator.get_params() == {**before, name: value}
    assert f"{name}={value!r}" in repr(estimator)  # the repr shows changed parameters
    assert type(estimator)(**estimator.get_params()).get_params() == estimator.get_params()


def test_unknown_parameter_lists_the_valid_ones(case):
    estimator = case[0]
    valid = sorted(estimator.get_params())
    with pytest.raises(ValueError, match=rf"(?s)Invalid parameter 'colour'.*{valid[0]}.*{valid[-1]}"):
        estimator.set_params(colour=1)


def test_parameters_are_keyword_only(case):
    estimator = case[0]
    first = next(iter(estimator.get_params().values()))
    with pytest.raises(TypeError, match="positional argument"):
        type(estimator)(first)


def test_fitted_attribute_before_fit_is_not_fitted_error(case):
    estimator, args, _, _, attribute = case
    with pytest.raises(NotFittedError, match=f"not fitted yet, so it has no {attribute}; call fit"):
        getattr(estimator, attribute)
    assert not hasattr(estimator, attribute)  # NotFittedError is an AttributeError
    with pytest.raises(SklearnNotFittedError):
        check_is_fitted(estimator)
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        estimator.nothing  # noqa: B018
    assert estimator.fit(*args) is estimator
    check_is_fitted(estimator)
    assert getattr(estimator, attribute) is not None


def test_validate_params_fails_before_any_work(case):
    estimator, args, _, (name, value, message), attribute = case
    estimator.set_params(**{name: value})  # construction and set_params do not check
    with pytest.raises(ValueError, match=message):
        estimator._validate_params()
    with pytest.raises(ValueError, match=message):
        estimator.fit(*args)
    assert not hasattr(estimator, attribute)


def test_validate_params_returns_normalised_values(case):
    estimator = case[0]
    params = estimator._validate_params()
    given = estimator.get_params()
    assert set(given) <= set(params) | {"preset", "use_color"}
    scalars = (int, float, str, bool)
    for name, value in given.items():
        if name in params and isinstance(value, tuple):  # a grid: a tuple of scalars
            assert params[name] == value and all(type(v) in scalars for v in params[name])
        elif name in params and value is not None:
            assert params[name] == value and type(params[name]) in scalars


def test_pickle_round_trip_keeps_parameters_and_fitted_attributes(case):
    import pickle

    estimator, args, _, _, attribute = case
    unfitted = pickle.loads(pickle.dumps(estimator))
    assert unfitted.get_params() == estimator.get_params() and not hasattr(unfitted, attribute)
    estimator.fit(*args)
    fitted = pickle.loads(pickle.dumps(estimator))
    assert fitted.get_params() == estimator.get_params()
    assert repr(getattr(fitted, attribute)) == repr(getattr(estimator, attribute))
