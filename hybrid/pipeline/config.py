"""The one configuration of `hybrid label`, saved beside every output.

Defaults are SPEC.md's (λ = 0.5, η = 0.8, w_ij = 1, probability floor 1e-6). Every field
can be set from a YAML/JSON file (``--config``) or ``key=value`` overrides
(``mrf.lam=0.7``) through :func:`hybrid.config.load_config`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from hybrid.engine.precision import check_matmul_precision

#: Labelings of seed 001 Table 2, by the names the CLI and reports use.
MODES: dict[str, str] = {
    "point_argmax": "argmax of the interpolated point probabilities (DetOnly)",
    "segment_argmax": "argmax of each segment's geometric-mean likelihood (DetSOnly)",
    "segment_mrf": "Potts+normal MRF over segments, alpha-expansion (DetS3DMRF, default)",
    "voxel_mrf": "Potts MRF over a voxel grid, alpha-expansion (Det3DMRF baseline)",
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
    #: "uniform" (w_ij = 1, the papers) or "contact" (k-NN contact counts, mean 1)
    edge_weights: str = "uniform"


@dataclass
class VoxelConfig:
    """Voxel-MRF baseline (mode ``voxel_mrf``); λ, floor and solver come from ``mrf``."""

    voxel_size: float = 0.05
    connectivity: int = 6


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


@dataclass
class PipelineConfig:
    """Everything `hybrid label` does, in one place."""

    mode: str = "segment_mrf"
    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    mrf: MRFConfig = field(default_factory=MRFConfig)
    voxel: VoxelConfig = field(default_factory=VoxelConfig)
    inference: InferenceConfig = field(default_factory=InferenceConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; choose one of {', '.join(MODES)}")
        if self.mrf.edge_weights not in ("uniform", "contact"):
            raise ValueError(f"mrf.edge_weights must be 'uniform' or 'contact', "
                             f"got {self.mrf.edge_weights!r}")
        if not 0.0 <= self.rules.delta <= 1.0:
            raise ValueError(f"rules.delta must lie in [0, 1], got {self.rules.delta}")
        check_matmul_precision(self.inference.matmul_precision, "inference.matmul_precision")

    def region_growing_params(self) -> dict:
        """Keyword arguments for :class:`segmentation.RegionGrowing`."""
        params = asdict(self.segmentation)
        del params["use_input_normals"]
        return params
