"""The hybrid labeling pipeline (the data flow of [Dual-task] and [DetSMRF]): model + region growing + segment
MRF + scene rules, with switchable stages for the ablations.

The configuration imports nothing heavy, so the command line can build its options
without loading torch; the labeler and its result load on first use.
"""

from hybrid.pipeline.config import (
    EDGE_WEIGHTS,
    MODES,
    UNARY_SCALES,
    CalibrationConfig,
    InferenceConfig,
    MRFConfig,
    PipelineConfig,
    RulesConfig,
    SegmentationConfig,
    VoxelConfig,
    load_pipeline_config,
)

_LAZY = {"HybridLabeler": "labeler", "PreparedCloud": "labeler",
         "fit_region_growing": "labeler", "RegionGrowingJob": "labeler",
         "LabelingResult": "result", "MRFSummary": "result", "REPORT_SCHEMA": "result"}

__all__ = ["EDGE_WEIGHTS", "MODES", "CalibrationConfig", "InferenceConfig", "MRFConfig",
           "PipelineConfig", "RulesConfig", "SegmentationConfig", "UNARY_SCALES", "VoxelConfig",
           "load_pipeline_config", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"hybrid.pipeline.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'hybrid.pipeline' has no attribute {name!r}")
