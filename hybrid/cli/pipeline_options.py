"""Options shared by `hybrid label` and `hybrid demo`: model, rules, stages, parameters."""

from __future__ import annotations

import argparse

from hybrid.fileio import check_input_file
from hybrid.pipeline import MODES, PipelineConfig, load_pipeline_config

#: (flag, config keys, type, help) for the parameters users change most. ``--lam`` sets the
#: lambda of both MRFs: a calibration fits the voxel MRF's own, which would otherwise
#: silently outrank the flag in ``--mode voxel_mrf``.
_SHORTCUTS = (
    ("--lam", ("mrf.lam", "voxel.lam"), float,
     "smoothing weight lambda of the segment and the voxel MRF (default 0.5)"),
    ("--eta", ("mrf.eta",), float, "normal gate |<n_i,n_j>| > eta (default 0.8)"),
    ("--votes", ("inference.votes",), int, "model votes per point (default 3)"),
    ("--delta", ("rules.delta",), float, "rules decide when the top-2 scenes differ by < "
                                         "delta (default 0.1; rules scoring)"),
    ("--scene-scoring", ("rules.scoring",), str,
     "scene correction: 'rules' ([Dual-task]), 'likelihood' of the detected elements or "
     "'logistic' on the elements' shares of the points (the last two need a calibration "
     "that fitted them)"),
    ("--preset", ("segmentation.preset",), str, "region-growing preset: auto or paper"),
    ("--device", ("inference.device",), str, "torch device for the model (default: cpu)"),
    ("--calibration", ("calibration.file",), str, "calibration file from `hybrid "
                                                  "calibrate`, 'auto' (default: the bundled "
                                                  "one with the bundled model) or 'none'"),
)


def add_pipeline_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model, rules and stages")
    group.add_argument("--model", metavar="CKPT", help="checkpoint (default: the bundled demo model)")
    group.add_argument("--rules", metavar="RULES", help="rules file (default: the bundled rules)")
    group.add_argument("--no-rules", action="store_true", help="keep the model's scene")
    group.add_argument("--mode", choices=list(MODES), default=None,
                       help="labeling: " + "; ".join(f"{k} = {v}" for k, v in MODES.items()))
    group.add_argument("--config", metavar="FILE", help="YAML/JSON pipeline config")
    group.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                       help="override any config value, e.g. --set mrf.edge_weights=contact "
                            "(repeatable)")
    for flag, keys, kind, text in _SHORTCUTS:
        sets = " ".join(f"--set {key}=..." for key in keys)
        group.add_argument(flag, type=kind, default=None, help=f"{text} [= {sets}]")


def pipeline_config(args: argparse.Namespace) -> PipelineConfig:
    """Defaults < calibration file < --config file < --set overrides < shortcut flags."""
    overrides = list(args.set)
    if args.mode is not None:
        overrides.append(f"mode={args.mode}")
    if args.no_rules:
        overrides.append("rules.enabled=false")
    for flag, keys, _, _ in _SHORTCUTS:
        value = getattr(args, flag.lstrip("-").replace("-", "_"))
        if value is not None:
            overrides.extend(f"{key}={value}" for key in keys)
    return load_pipeline_config(args.config, overrides, model=args.model)


def check_pipeline_files(args: argparse.Namespace, config: PipelineConfig) -> None:
    """Refuse, before any work, a ``--model`` or ``--rules`` path that is missing or a
    folder, and a ``--device`` this torch build cannot use."""
    if args.model is not None:
        check_input_file(args.model, "--model checkpoint", " (e.g. DIR/best.pt)")
    if args.rules is not None and config.rules.enabled:
        check_input_file(args.rules, "--rules file")
    if config.inference.device is not None:
        from hybrid.engine.distributed import resolve_device

        resolve_device(config.inference.device)


def pipeline_inputs(args: argparse.Namespace) -> list[str]:
    """The files the pipeline options read (``--model``, ``--rules``, ``--config``,
    ``--calibration``), so that an output never replaces one of them."""
    keywords = ("auto", "none", "default")
    return [path for path in (args.model, args.rules, args.config, args.calibration)
            if path and str(path).lower() not in keywords]
