"""Calibration of the hybrid pipeline on a validation split.

One inference and one segmentation per validation room are cached; from them
:class:`Calibrator` fits the temperatures of the class and scene probabilities (NLL),
per-class decision biases (mIoU of the segment argmax, :mod:`.bias`), a segment classifier
over each segment's mean probabilities and geometry (:mod:`.segment_classifier`, kept when
it gains out of fold), the segment MRF's lambda, eta and edge weighting and the voxel MRF's lambda (mIoU), and
the rules' delta and presence thresholds (scene accuracy with rules, kept when it
gains under cross-validation). The result is a
versioned :class:`Calibration` file that :func:`hybrid.pipeline.load_pipeline_config`
applies as a configuration layer (``hybrid calibrate``; docs/pipeline.md).

Everything loads on first use, so `hybrid --help` (which reads the default grids from
:mod:`hybrid.calibration.grids`) imports neither scipy nor torch.
"""

_LAZY = {"BUNDLED_CALIBRATION": "file", "CALIBRATION_FORMAT": "file", "Calibration": "file",
         "resolve_calibration": "file", "apply_temperature": "temperature",
         "fit_temperature": "temperature", "temperature_nll": "temperature",
         "apply_class_bias": "bias", "fit_class_bias": "bias",
         "SegmentClassifier": "segment_classifier", "segment_features": "segment_classifier",
         "Calibrator": "fit", "calibrate": "fit"}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"hybrid.calibration.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'hybrid.calibration' has no attribute {name!r}")
