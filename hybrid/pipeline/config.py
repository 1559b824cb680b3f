"""The one configuration of `hybrid label`, saved beside every output.

Defaults are the papers' (λ = 0.5, η = 0.8, w_ij = 1, probability floor 1e-6). Every
field can be set from a YAML/JSON file (``--config``) or ``key=value`` overrides
(``mrf.lam=0.7``) through :func:`hybrid.config.load_config`. :func:`load_pipeline_config`
adds a fitted calibration file (:mod:`hybrid.calibration`) as a layer between the
defaults and the user's file and overrides. A config checks every stage's parameters
when it is built, with the checks of the estimators that will use them, so a bad value
fails before a model is loaded or a cloud is read.
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

from hybrid.calibration.bias import check_class_bias
from hybrid.config import check_choice, check_number
from hybrid.engine.precision import check_matmul_precision

#: Labelings of [DetSMRF] Table 2, by the names the CLI and reports use.
MODES: dict[str, str] = {
    "point_argmax": "argmax of the interpolated point probabilities (DetOnly)",
    "segment_argmax": "argmax of each segment's geometric-mean likelihood (DetSOnly)",
    "segment_mrf": "Potts+normal MRF over segments, alpha-expansion (DetS3DMRF, default)",
    "voxel_mrf": "Potts MRF over a voxel grid, alpha-expansion (Det3DMRF baseline)",
}

#: Pairwise weightings of the segment MRF (``mrf.edge_weights``); the factor multiplies
#: lambda and the normal gate.
EDGE_WEIGHTS: dict[str, str] = {
    "uniform": "w_ij = 1 ([DetSMRF])",
    "contact": "k-NN contact counts across the boundary, mean 1",
    "contrast": "contact x exp(-beta |c_i - c_j|^2) x |<n_i, n_j>|, mean 1 "
                "(GrabCut-style, mrf.contrast_weights)",
}

#: Data-term scalings of the segment MRF (``mrf.unary_scale``).
UNARY_SCALES: dict[str, str] = {
    "mean": "negative log geometric mean per segment ([DetSMRF])",
    "size": "the same times |segment| / mean |segment| (the point-level data term)",
}

#: How the scene is corrected (``rules.scoring``).
SCORINGS: dict[str, str] = {
    "rules": "[Dual-task]'s rules decide between the scenes within delta of the top",
    "likelihood": "model probabilities x likelihood of the detected elements, every scene "
                  "(rules.SceneLikelihood)",
    "logistic": "a logistic model of the model's scene log-probabilities and the elements' "
                "shares of the points, every scene (rules.SceneLogistic)",
}


@dataclass
class SegmentationConfig:
    """:class:`segmentation.RegionGrowing` parameters; None takes the preset's value."""

    preset: str = "auto"
    k: int | None = None
    theta_deg: float | None = None
    color_threshold: float | None = None
    curvature_threshold: float | None = None
    min_size: int | None = None
    merge_color_threshold: float | None = None
    merge_theta_deg: float | None = None
    sparse_k: int | None = None
    sparse_radius: float | None = None
    voxel_size: float | None = None
    use_color: bool = True
    #: use normals stored in the input instead of estimating them (synthetic rooms carry
    #: exact mesh normals; estimating keeps figures honest for real scans)
    use_input_normals: bool = False


@dataclass
class MRFConfig:
    """Segment MRF: E = Σ Ψ_v + λ Σ w_ij [y_i≠y_j][|<n_i,n_j>| > η] ([DetSMRF])."""

    lam: float = 0.5
    eta: float = 0.8
    floor: float = 1e-6
    method: str = "expansion"
    max_cycles: int = 100
    #: a key of EDGE_WEIGHTS: "uniform" (w_ij = 1, the papers), "contact" or "contrast"
    edge_weights: str = "uniform"
    #: a key of UNARY_SCALES: "mean" (the papers) or "size" (segments weigh by their points)
    unary_scale: str = "mean"


@dataclass
class VoxelConfig:
    """Voxel-MRF baseline (mode ``voxel_mrf``); λ, floor and solver come from ``mrf``."""

    voxel_size: float = 0.05
    connectivity: int = 6
    #: lambda of the voxel MRF; None takes ``mrf.lam`` (a voxel graph has other degrees)
    lam: float | None = None


@dataclass
class InferenceConfig:
    """Whole-scene inference (:func:`hybrid.infer.predict`)."""

    votes: int = 3
    n_points: int = 4096
    batch_size: int = 8
    #: predict at most this many anchor points, interpolate the rest by 3-NN; None = all
    max_points: int | None = 60_000
    device: str | None = None
    seed: int = 0
    #: float32 matrix-product precision: "highest", "high" or "medium" (bfloat16 products
    #: where the CPU has them, as the bundled model was trained; the same scores as
    #: "highest" and a faster forward, docs/training.md)
    matmul_precision: str = "medium"


@dataclass
class RulesConfig:
    """Scene correction by scene-element rules."""

    enabled: bool = True
    #: rules decide only when the top-2 scene probabilities differ by less than delta
    delta: float = 0.1
    #: an element is present with at least this many points; None: the rules file's value
    #: (rules scoring only)
    presence_min_points: int | None = None
    #: ... or at least this fraction of the cloud's points; None: the rules file's value.
    #: The likelihood scoring detects an element by this fraction alone (rules.detected)
    presence_min_fraction: float | None = None
    #: "rules" ([Dual-task]'s rules decide between the scenes within delta) or
    #: "likelihood" (every scene, weighed by the likelihood of the detected elements,
    #: rules.SceneLikelihood: needs detection_rates, which `hybrid calibrate` fits) or
    #: "logistic" (every scene, by a logistic model of the elements' shares of the points,
    #: rules.SceneLogistic: needs scene_logistic, which `hybrid calibrate` fits)
    scoring: str = "rules"
    #: likelihood scoring: the weight w of the element likelihood, in [0, 1]
    likelihood_weight: float = 0.5
    #: likelihood scoring: per scene, the rate at which each class is detected in its
    #: rooms, (n_scenes, n_classes) in the taxonomy's order; None: not fitted
    detection_rates: list[list[float]] | None = None
    #: logistic scoring: the fitted weights (rules.SceneLogistic.to_dict, classes and
    #: scenes in the taxonomy's order); None: not fitted
    scene_logistic: dict | None = None


@dataclass
class CalibrationConfig:
    """Temperatures and decision biases applied to the model's probabilities, and where
    the values came from.

    ``p_T(c) ∝ exp(log p(c) / T)``, before the MRF unaries and the rules' margin; T = 1
    leaves the model's probabilities unchanged. The class biases (one log-bias per
    class, :mod:`hybrid.calibration.bias`) shift what the labelings decide on, ``log
    p_T(c) + b_c``: ``segment_class_bias`` the segment argmax and MRF,
    ``point_class_bias`` the point argmax and the voxel MRF; the reported probabilities
    stay ``p_T``. None (or zeros) leaves the argmax.
    """

    #: calibration file: None (not chosen; `hybrid label` and ``HybridLabeler.from_files``
    #: take "auto"), "auto" (the bundled one when the bundled model is used), "none", or a
    #: path; after :func:`load_pipeline_config` it names the file applied, or "none"
    file: str | None = None
    class_temperature: float = 1.0
    scene_temperature: float = 1.0
    segment_class_bias: list[float] | None = None
    point_class_bias: list[float] | None = None
    #: the segment labelings decide on the calibration file's segment classifier
    #: (:mod:`hybrid.calibration.segment_classifier`) when it has one; false gives
    #: [DetSMRF]'s unaries (with ``segment_class_bias``)
    segment_classifier: bool = True


@dataclass
class PipelineConfig:
    """Everything `hybrid label` does, in one place."""

    mode: str = "segment_mrf"
    #: run region growing in a second thread while the model predicts (the two stages
    #: are independent; the same results, less wall time); false runs them one after
    #: the other, e.g. to time each stage alone
    concurrent_stages: bool = True
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    mrf: MRFConfig = field(default_factory=MRFConfig)
    voxel: VoxelConfig = field(default_factory=VoxelConfig)
    inference: InferenceConfig = field(default_factory=InferenceConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; choose one of {', '.join(MODES)}")
        if not isinstance(self.concurrent_stages, bool):
            raise TypeError(f"concurrent_stages must be true or false, got "
                            f"{self.concurrent_stages!r}")
        check_choice(self.mrf.edge_weights, "mrf.edge_weights", EDGE_WEIGHTS)
        check_choice(self.mrf.unary_scale, "mrf.unary_scale", UNARY_SCALES)
        check_matmul_precision(self.inference.matmul_precision, "inference.matmul_precision")
        # the stages first: `--lam -1` sets mrf.lam and voxel.lam, and mrf.lam is the one
        # to name
        self._validate_stages()
        _check_calibrated_values(self)

    def _validate_stages(self) -> None:
        """Every stage's parameters, by the checks of the estimators that use them.

        Raises
        ------
        ValueError, TypeError
            The first bad value, its message prefixed with the config section.
        """
        # imported here: building a config for `--help` must not load numba
        import mrf
        import segmentation

        checks = {
            "segmentation": lambda: segmentation.RegionGrowing(
                **self.region_growing_params())._validate_params(),
            "mrf": lambda: mrf.SegmentMRF(**self.segment_mrf_params())._validate_params(),
            "voxel": lambda: mrf.VoxelMRF(**self.voxel_mrf_params())._validate_params(),
            "inference": lambda: [check_number(value, name, numbers.Integral, min_val=low)
                                  for name, value, low in self._inference_counts()],
            "rules": lambda: check_number(self.rules.delta, "delta", numbers.Real, min_val=0.0,
                                          max_val=1.0),
        }
        for section, check in checks.items():
            try:
                check()
            except (TypeError, ValueError) as exc:
                # "theta_deg == 120, ..." -> "segmentation.theta_deg == 120, ..."
                name = str(exc).split(" ", 1)[0]
                known = name in asdict(getattr(self, section))
                raise type(exc)(f"{section}{'.' if known else ': '}{exc}") from None

    def _inference_counts(self) -> list[tuple[str, object, int]]:
        # (name, value, minimum) of the integer inference options
        inf = self.inference
        counts = [("votes", inf.votes, 1), ("n_points", inf.n_points, 1),
                  ("batch_size", inf.batch_size, 1), ("seed", inf.seed, 0)]
        return counts + ([] if inf.max_points is None else [("max_points", inf.max_points, 1)])

    def region_growing_params(self) -> dict:
        """Keyword arguments for :class:`segmentation.RegionGrowing`: the ``segmentation``
        options it has a parameter of."""
        import segmentation

        return _params_of(segmentation.RegionGrowing(), asdict(self.segmentation))

    def segment_mrf_params(self) -> dict:
        """Keyword arguments for :class:`mrf.SegmentMRF`: the ``mrf`` options it has a
        parameter of."""
        import mrf

        return _params_of(mrf.SegmentMRF(), asdict(self.mrf))

    def voxel_mrf_params(self) -> dict:
        """Keyword arguments for :class:`mrf.VoxelMRF`: the ``voxel`` options, and λ,
        floor and solver from ``mrf``."""
        import mrf

        voxel = {k: v for k, v in asdict(self.voxel).items() if v is not None}  # None: mrf's
        return _params_of(mrf.VoxelMRF(), {**asdict(self.mrf), **voxel})


def _params_of(estimator: object, options: dict) -> dict:
    # the options named as one of the estimator's parameters (get_params lists them)
    return {name: options[name] for name in estimator.get_params() if name in options}


def _check_calibrated_values(config: PipelineConfig) -> None:
    # the values a calibration file sets; the rest is checked where it is used
    for key in ("class_temperature", "scene_temperature"):
        value = getattr(config.calibration, key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1e6:
            raise ValueError(f"calibration.{key} must be a number > 0 (1 = unchanged), "
                             f"got {value!r}")
    for key in ("segment_class_bias", "point_class_bias"):
        check_class_bias(getattr(config.calibration, key), name=f"calibration.{key}")
    if not isinstance(config.calibration.segment_classifier, bool):
        raise ValueError("calibration.segment_classifier must be true or false, got "
                         f"{config.calibration.segment_classifier!r}")
    points = config.rules.presence_min_points
    if points is not None and (isinstance(points, bool) or not isinstance(points, int)
                               or points < 1):
        raise ValueError(f"rules.presence_min_points must be an integer >= 1 or null (= the "
                         f"rules file's), got {points!r}")
    fraction = config.rules.presence_min_fraction
    if fraction is not None and (isinstance(fraction, bool) or not isinstance(fraction, int | float)
                                 or not 0 <= fraction <= 1):
        raise ValueError(f"rules.presence_min_fraction must lie in [0, 1] or be null (= the "
                         f"rules file's), got {fraction!r}")
    check_choice(config.rules.scoring, "rules.scoring", SCORINGS)
    weight = config.rules.likelihood_weight
    if isinstance(weight, bool) or not isinstance(weight, int | float) or not 0 <= weight <= 1:
        raise ValueError(f"rules.likelihood_weight must lie in [0, 1], got {weight!r}")
    if config.rules.scoring == "likelihood" and config.rules.detection_rates is None:
        raise ValueError("rules.scoring 'likelihood' needs rules.detection_rates: fit them "
                         "with `hybrid calibrate`, or use a calibration file that has them")
    if config.rules.scoring == "logistic" and config.rules.scene_logistic is None:
        raise ValueError("rules.scoring 'logistic' needs rules.scene_logistic: fit it with "
                         "`hybrid calibrate`, or use a calibration file that has it")


def load_pipeline_config(path: str | os.PathLike | None = None, overrides: Iterable[str] = (),
                         *, model: str | os.PathLike | None = None) -> PipelineConfig:
    """The pipeline configuration with its calibration: defaults < calibration file <
    the YAML/JSON file at ``path`` < ``key=value`` overrides.

    The calibration is chosen by ``calibration.file`` (from ``path`` or ``overrides``;
    unset means ``auto``): ``auto`` applies the bundled calibration when ``model`` is
    None (the bundled model), ``none`` applies nothing, anything else is a calibration
    file (:class:`hybrid.calibration.Calibration`). The returned config's
    ``calibration.file`` names the file applied, or ``"none"``.

    Raises
    ------
    InputError
        On a bad config, or a calibration file that is missing or malformed.
    """
    from hybrid.calibration.file import resolve_calibration
    from hybrid.config import load_config

    overrides = list(overrides)
    chosen = load_config(PipelineConfig, path, overrides)
    calibration = resolve_calibration(chosen.calibration.file, model)
    if calibration is None:
        chosen.calibration.file = "none"
        return chosen
    config = load_config(PipelineConfig, path, overrides, base=calibration.config_values())
    config.calibration.file = calibration.source
    return config
