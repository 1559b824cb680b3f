"""The calibration file: fitted pipeline values, versioned, with the scores behind them.

Layout (JSON, ``format`` = :data:`CALIBRATION_FORMAT`)::

    {"format": "hybrid-calibration/1",
     "values": {"calibration": {"class_temperature": .., "scene_temperature": ..,
                                "class_bias": [..] or null},
                "mrf": {"lam": .., "eta": .., "edge_weights": ..}, "voxel": {"lam": ..},
                "rules": {"delta": .., "presence_min_points": .., "presence_min_fraction": ..}},
     "validation": {"before": {...}, "after": {...}},   # scores measured on the fit rooms
     "fitted_on": {"data": .., "split": .., "rooms": .., "model": .., "model_sha256": ..,
                   "rules": .., "rules_sha256": ..},
     "search": {...},                                   # the grids and every score
     "segment_classifier": {...} or absent,             # SegmentClassifier.to_dict()
     "created": .., "hybrid": .., "seconds": ..}

``values`` are :class:`~hybrid.pipeline.PipelineConfig` keys, so a calibration is a
layer of configuration: :func:`hybrid.pipeline.load_pipeline_config` puts it between the
defaults and the user's file and ``--set`` overrides.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from hybrid.assets import ASSETS_DIR, DEMO_MODEL
from hybrid.errors import InputError

#: Version tag of the file layout; bump it when a key changes meaning or disappears.
CALIBRATION_FORMAT = "hybrid-calibration/1"
#: The calibration fitted for the bundled model (``hybrid calibrate``, docs/pipeline.md).
BUNDLED_CALIBRATION = ASSETS_DIR / "calibration.json"


@dataclass
class Calibration:
    """Fitted pipeline values and where they came from.

    Attributes
    ----------
    values : dict
        Nested :class:`~hybrid.pipeline.PipelineConfig` keys to values.
    validation : dict
        Scores measured on the fit rooms, ``before`` (the config the fit started
        from) and ``after`` (with ``values``).
    fitted_on : dict
        Data set, split, room count, model and rules files (with SHA-256).
    search : dict
        The candidate grids and their scores.
    meta : dict
        ``created``, ``hybrid`` version, ``seconds`` of the fit.
    segment_classifier : dict or None
        A fitted segment classifier's stored form
        (:meth:`~hybrid.calibration.segment_classifier.SegmentClassifier.to_dict`).
    source : str
        The file it was read from (``"<unsaved>"`` before :meth:`save`).
    """

    values: dict
    validation: dict = field(default_factory=dict)
    fitted_on: dict = field(default_factory=dict)
    search: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    segment_classifier: dict | None = None
    source: str = "<unsaved>"

    def config_values(self) -> dict:
        """``values`` as a nested mapping for :func:`hybrid.config.load_config` (``base``)."""
        return json.loads(json.dumps(self.values))

    def apply(self, config):
        """A copy of ``config`` (a PipelineConfig) with this calibration's values set."""
        from hybrid.config import config_from_dict, config_to_dict

        data = config_to_dict(config)
        _merge_values(data, self.config_values())
        data["calibration"]["file"] = self.source
        return config_from_dict(type(config), data)

    def classifier(self):
        """The :class:`~hybrid.calibration.segment_classifier.SegmentClassifier` of this
        file, or None when it has none."""
        from hybrid.calibration.segment_classifier import SegmentClassifier

        if self.segment_classifier is None:
            return None
        return SegmentClassifier.from_dict(self.segment_classifier)

    def to_dict(self) -> dict:
        extra = ({} if self.segment_classifier is None
                 else {"segment_classifier": self.segment_classifier})
        return {"format": CALIBRATION_FORMAT, "values": self.values,
                "validation": self.validation, "fitted_on": self.fitted_on,
                "search": self.search, **extra, **self.meta}

    def save(self, path: str | os.PathLike) -> Path:
        """Write the file atomically; ``source`` becomes ``path``."""
        from hybrid.fileio import write_json

        out = write_json(path, self.to_dict())
        self.source = os.fspath(path)
        return out

    @classmethod
    def load(cls, path: str | os.PathLike) -> Calibration:
        """Read a calibration file.

        Raises
        ------
        InputError
            When the file is missing, not JSON, of another format, or its values are
            not valid pipeline settings.
        """
        from hybrid.config import load_config
        from hybrid.pipeline.config import PipelineConfig

        path = Path(path)
        if not path.is_file():
            raise InputError(f"calibration file {path} does not exist (fit one with `hybrid "
                             "calibrate`, or pass --calibration none)")
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"calibration file {path} is not JSON: {exc}") from None
        if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise InputError(f"calibration file {path} has format {found!r}; this version "
                             f"reads {CALIBRATION_FORMAT!r} (refit with `hybrid calibrate`)")
        values = data.get("values")
        if not isinstance(values, dict):
            raise InputError(f"calibration file {path} has no 'values' mapping")
        try:
            load_config(PipelineConfig, base=values)
        except InputError as exc:
            raise InputError(f"calibration file {path}: {exc}") from None
        meta = {k: v for k, v in data.items() if k not in (
            "format", "values", "validation", "fitted_on", "search", "segment_classifier")}
        calibration = cls(values=values, validation=data.get("validation") or {},
                          fitted_on=data.get("fitted_on") or {},
                          search=data.get("search") or {}, meta=meta,
                          segment_classifier=data.get("segment_classifier"),
                          source=os.fspath(path))
        try:
            calibration.classifier()  # refused here, not when a cloud is labeled
        except InputError as exc:
            raise InputError(f"calibration file {path}: {exc}") from None
        return calibration


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file (model and rules files a calibration was fitted with)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def resolve_calibration(choice: str | None, model: str | os.PathLike | None = None
                        ) -> Calibration | None:
    """The calibration ``calibration.file`` asks for, or None.

    Parameters
    ----------
    choice : str or None
        None or ``"auto"``: the bundled calibration when ``model`` is the bundled model
        (None or its path) and the file exists; ``"none"``: no calibration; otherwise a
        calibration file's path.
    model : path, optional
        The checkpoint that will be used (None: the bundled one). A calibration fitted
        for another checkpoint still applies, with a warning.
    """
    if choice is not None and str(choice).lower() == "none":
        return None
    bundled_model = model is None or Path(model).resolve() == DEMO_MODEL.resolve()
    if choice is None or str(choice).lower() == "auto":
        if not bundled_model or not BUNDLED_CALIBRATION.is_file():
            return None
        return Calibration.load(BUNDLED_CALIBRATION)
    calibration = Calibration.load(choice)
    fitted = calibration.fitted_on.get("model_sha256")
    model_path = DEMO_MODEL if model is None else Path(model)
    if fitted and model_path.is_file() and file_sha256(model_path) != fitted:
        warnings.warn(f"calibration {choice} was fitted for another checkpoint than "
                      f"{model_path}; its values apply anyway (refit with `hybrid calibrate`)",
                      UserWarning, stacklevel=2)
    return calibration


def _merge_values(data: dict, values: dict) -> None:
    for key, value in values.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            _merge_values(data[key], value)
        else:
            data[key] = value
