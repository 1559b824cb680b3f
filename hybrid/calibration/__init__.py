"""Calibration of the hybrid pipeline on a validation split.

One inference and one segmentation per validation room are cached; from them
:class:`Calibrator` fits the temperatures of the class and scene probabilities (NLL),
the segment MRF's lambda, eta and edge weighting and the voxel MRF's lambda (mIoU), and
the rules' delta and presence thresholds (scene accuracy with rules). The result is a
versioned :class:`Calibration` file that :func:`hybrid.pipeline.load_pipeline_config`
applies as a configuration layer (``hybrid calibrate``; docs/pipeline.md).

The package imports no torch; the calibrator loads on first use.
"""

from hybrid.calibration.file import (
    BUNDLED_CALIBRATION,
    CALIBRATION_FORMAT,
    Calibration,
    resolve_calibration,
)
from hybrid.calibration.temperature import apply_temperature, fit_temperature, temperature_nll

_LAZY = {"Calibrator": "fit", "calibrate": "fit"}

__all__ = ["BUNDLED_CALIBRATION", "CALIBRATION_FORMAT", "Calibration", "apply_temperature",
           "fit_temperature", "resolve_calibration", "temperature_nll", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"hybrid.calibration.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'hybrid.calibration' has no attribute {name!r}")
