"""The one configuration of `hybrid label`, saved beside every output.

Defaults are the papers' (λ = 0.5, η = 0.8, w_ij = 1, probability floor 1e-6). Every field
can be set from a YAML/JSON file (``--config``) or ``key=value`` overrides
(``mrf.lam=0.7``) through :func:`hybrid.config.load_config`. :func:`load_pipeline_config`
adds a fitted calibration file (:mod:`hybrid.calibration`) as a layer between the
defaults and the user's file and overrides.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

from hybrid.engine.precision import check_matmul_precision

#: Labelings of seed 001 Table 2, by the names the CLI and reports use.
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
    """Segment MRF: E = Σ Ψ_v + λ Σ w_ij [y_i≠y_j][|<n_i,n_j>| > η] (SPEC data flow)."""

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
    #: float32 matrix-product precision: "highest", "high" or "medium" (bfloat16 on AMX CPUs)
    matmul_precision: str = "highest"


@dataclass
class RulesConfig:
    """Scene correction by scene-element rules."""

    enabled: bool = True
    #: rules decide only when the top-2 scene probabilities differ by less than delta
    delta: float = 0.1
    #: an element is present with at least this many points; None: the rules file's value
    presence_min_points: int | None = None
    #: ... or at least this fraction of the cloud's points; None: the rules file's value
    presence_min_fraction: float | None = None


@dataclass
class CalibrationConfig:
    """Temperatures applied to the model's probabilities, and where the values came from.

    ``p_T(c) ∝ exp(log p(c) / T)``, before the MRF unaries and the rules' margin; T = 1
    leaves the model's probabilities unchanged.
    """

    #: calibration file: None (not chosen; `hybrid label` and ``HybridLabeler.from_files``
    #: take "auto"), "auto" (the bundled one when the bundled model is used), "none", or a
    #: path; after :func:`load_pipeline_config` it names the file applied, or "none"
    file: str | None = None
    class_temperature: float = 1.0
    scene_temperature: float = 1.0


@dataclass
class PipelineConfig:
    """Everything `hybrid label` does, in one place."""

    mode: str = "segment_mrf"
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    mrf: MRFConfig = field(default_factory=MRFConfig)
    voxel: VoxelConfig = field(default_factory=VoxelConfig)
    inference: InferenceConfig = field(default_factory=InferenceConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; choose one of {', '.join(MODES)}")
        if self.mrf.edge_weights not in EDGE_WEIGHTS:
            raise ValueError(f"mrf.edge_weights must be one of {', '.join(EDGE_WEIGHTS)}, "
                             f"got {self.mrf.edge_weights!r}")
        if self.mrf.unary_scale not in UNARY_SCALES:
            raise ValueError(f"mrf.unary_scale must be one of {', '.join(UNARY_SCALES)}, "
                             f"got {self.mrf.unary_scale!r}")
        if not 0.0 <= self.rules.delta <= 1.0:
            raise ValueError(f"rules.delta must lie in [0, 1], got {self.rules.delta}")
        _check_calibrated_values(self)
        check_matmul_precision(self.inference.matmul_precision, "inference.matmul_precision")

    def region_growing_params(self) -> dict:
        """Keyword arguments for :class:`segmentation.RegionGrowing`."""
        params = asdict(self.segmentation)
        del params["use_input_normals"]
        return params


def _check_calibrated_values(config: PipelineConfig) -> None:
    # the values a calibration file sets; the rest is checked where it is used
    for key in ("class_temperature", "scene_temperature"):
        value = getattr(config.calibration, key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1e6:
            raise ValueError(f"calibration.{key} must be a number > 0 (1 = unchanged), "
                             f"got {value!r}")
    lam = config.voxel.lam
    if lam is not None and (isinstance(lam, bool) or not isinstance(lam, int | float)
                            or not 0 <= lam < float("inf")):
        raise ValueError(f"voxel.lam must be a number >= 0 or null (= mrf.lam), got {lam!r}")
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
