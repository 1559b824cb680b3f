"""`hybrid calibrate`: fit temperatures, class biases, MRF and rules values on a validation
split."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid.cli.pipeline_options import (
    add_pipeline_options,
    check_pipeline_files,
    pipeline_config,
    pipeline_inputs,
)

_EPILOG = """\
examples:
  hybrid calibrate --data out/synth --out calibration.json
      fit for the bundled model on the val split of a `hybrid synth` data set
  hybrid calibrate --data D --model run/best.pt --rules rules.json --out run/calibration.json
  hybrid label room.ply --model run/best.pt --calibration run/calibration.json

The fit starts from the uncalibrated defaults (or --config/--set/--calibration FILE);
inference and segmentation run once per room, every grid point is scored from that cache.
"""


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _ints(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None


def _names(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from hybrid.calibration import grids as fit
    from hybrid.pipeline import EDGE_WEIGHTS, UNARY_SCALES

    def show(values) -> str:
        return ",".join(str(v) for v in values)

    parser = subparsers.add_parser(
        "calibrate", help="fit temperatures, class biases, MRF and rules values on a "
                          "validation split",
        description="Run inference and region growing once per room of SPLIT, then fit: "
        "temperatures of the class and scene probabilities (NLL), per-class decision "
        "biases of the segment and of the point labelings (coordinate ascent on their "
        "argmax mIoU, shrunk by cross-validation over rooms), a segment classifier "
        "(an MLP from each segment's mean log-probabilities and geometry, kept when it "
        "gains out of fold), the segment MRF's "
        "lambda, eta and edge weighting and the voxel MRF's lambda (grid search, best "
        "mIoU; also its data-term scaling), and the scene correction: the rules' delta or "
        "the likelihood scoring's weight, with presence thresholds, or the logistic scoring's "
        "penalty (best scene accuracy, "
        "kept when it gains under cross-validation). "
        "Writes a versioned calibration file with the fitted values and the validation "
        "scores before and after (mIoU of the four labelings, scene accuracy, ECE); "
        "`hybrid label --calibration FILE` applies it.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, nargs="+", metavar="DATA",
                        help="data set root (S3DIS layout); several roots are fitted on "
                             "together (e.g. scanner and RGB-D rooms)")
    parser.add_argument("--split", default="val", help="split to fit on (default val)")
    parser.add_argument("--out", required=True, type=Path, help="calibration file to write")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    parser.add_argument("--limit", type=int, help="fit on the first N rooms only")
    parser.add_argument("--cache-dir", help="cache for parsed rooms (npz)")
    grid = parser.add_argument_group("search grids (comma-separated)")
    grid.add_argument("--bias-grid", type=_floats, default=list(fit.DEFAULT_BIAS_GRID),
                      help=f"candidate values of each class bias, log-probability units "
                           f"(default {show(fit.DEFAULT_BIAS_GRID)})")
    grid.add_argument("--bias-shrinkages", type=_floats,
                      default=list(fit.DEFAULT_BIAS_SHRINKAGES),
                      help=f"scale factors of the fitted class biases that cross-validation "
                           f"chooses from (default {show(fit.DEFAULT_BIAS_SHRINKAGES)})")
    grid.add_argument("--bias-folds", type=int, default=2,
                      help="folds of rooms for that choice (default 2)")
    grid.add_argument("--lams", type=_floats, default=list(fit.DEFAULT_LAMS),
                      help=f"segment-MRF lambda (default {show(fit.DEFAULT_LAMS)})")
    grid.add_argument("--etas", type=_floats, default=list(fit.DEFAULT_ETAS),
                      help=f"normal gate eta (default {show(fit.DEFAULT_ETAS)})")
    grid.add_argument("--edge-weights", type=_names, default=list(EDGE_WEIGHTS),
                      help=f"weightings to compare (default {show(EDGE_WEIGHTS)})")
    grid.add_argument("--unary-scales", type=_names, default=list(UNARY_SCALES),
                      help=f"segment data terms to compare (default {show(UNARY_SCALES)})")
    grid.add_argument("--voxel-lams", type=_floats, default=list(fit.DEFAULT_VOXEL_LAMS),
                      help=f"voxel-MRF lambda; empty keeps it (default "
                           f"{show(fit.DEFAULT_VOXEL_LAMS)})")
    grid.add_argument("--deltas", type=_floats, default=list(fit.DEFAULT_DELTAS),
                      help=f"rules delta; empty keeps the rules values (default "
                           f"{show(fit.DEFAULT_DELTAS)})")
    grid.add_argument("--presence-points", type=_ints, default=list(fit.DEFAULT_PRESENCE_POINTS),
                      help=f"rules presence_min_points (default "
                           f"{show(fit.DEFAULT_PRESENCE_POINTS)})")
    grid.add_argument("--presence-fractions", type=_floats,
                      default=list(fit.DEFAULT_PRESENCE_FRACTIONS),
                      help=f"rules presence_min_fraction (default "
                           f"{show(fit.DEFAULT_PRESENCE_FRACTIONS)})")
    grid.add_argument("--likelihood-weights", type=_floats,
                      default=list(fit.DEFAULT_LIKELIHOOD_WEIGHTS),
                      help=f"weights w of the likelihood scene scoring, tried beside the rules' "
                           f"deltas; empty: the rules only (default "
                           f"{show(fit.DEFAULT_LIKELIHOOD_WEIGHTS)})")
    grid.add_argument("--logistic-l2s", type=_floats, default=list(fit.DEFAULT_LOGISTIC_L2S),
                      help=f"L2 penalties of the logistic scene scoring (the elements' shares "
                           f"of the points), tried beside them; empty: none (default "
                           f"{show(fit.DEFAULT_LOGISTIC_L2S)})")
    grid.add_argument("--rules-folds", type=int, default=2,
                      help="folds of rooms that cross-validate the scene correction's choice "
                           "(default 2)")
    grid.add_argument("--min-gain", type=float, default=fit.DEFAULT_MIN_GAIN,
                      help=f"validation mIoU an MRF lambda > 0 must gain over lambda 0, or class "
                           f"biases over none, and cross-validated scene accuracy the rules "
                           f"must gain over the model, to be kept (default "
                           f"{fit.DEFAULT_MIN_GAIN}; 0 takes the best)")
    grid.add_argument("--no-segment-classifier", action="store_true",
                      help="fit no segment classifier: the segment labelings keep [DetSMRF]'s "
                           "mean log-probabilities (with the class biases)")
    grid.add_argument("--classifier-folds", type=int, default=2,
                      help="folds of rooms that score the segment classifier out of fold "
                           "(default 2)")
    grid.add_argument("--classifier-epochs", type=int, default=80,
                      help="training epochs of the segment classifier (default 80)")
    grid.add_argument("--no-temperatures", action="store_true",
                      help="keep the temperatures of the starting config")
    grid.add_argument("--no-class-bias", action="store_true",
                      help="keep the class biases of the starting config (none by default)")
    grid.add_argument("--nll-points", type=int, default=200_000,
                      help="labeled points the class temperature is fitted on (default 200000)")
    add_pipeline_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybrid.assets import DEFAULT_RULES
    from hybrid.calibration import Calibrator
    from hybrid.calibration.file import file_sha256
    from hybrid.config import config_to_dict
    from hybrid.engine.dataset import load_split
    from hybrid.errors import InputError
    from hybrid.fileio import check_output_file
    from hybrid.infer import demo_model_path
    from hybrid.pipeline import HybridLabeler

    # refused before any work: an existing --out (without --overwrite), a folder, a path
    # under a file, or one of the files this fit reads
    check_output_file(args.out, pipeline_inputs(args), overwrite=args.overwrite)
    if args.limit is not None and args.limit < 1:
        raise InputError(f"--limit must be >= 1, got {args.limit}")
    if args.calibration is None:
        args.calibration = "none"  # fit from the uncalibrated defaults
    config = pipeline_config(args)
    check_pipeline_files(args, config)
    calibrator = Calibrator(
        temperatures=not args.no_temperatures, class_bias=not args.no_class_bias,
        bias_grid=args.bias_grid, bias_shrinkages=args.bias_shrinkages,
        bias_folds=args.bias_folds, segment_classifier=not args.no_segment_classifier,
        classifier_folds=args.classifier_folds, classifier_epochs=args.classifier_epochs,
        lams=args.lams, etas=args.etas,
        edge_weights=args.edge_weights, unary_scales=args.unary_scales, voxel_lams=args.voxel_lams, deltas=args.deltas,
        presence_min_points=args.presence_points,
        presence_min_fractions=args.presence_fractions,
        likelihood_weights=args.likelihood_weights, logistic_l2s=args.logistic_l2s,
        rules_folds=args.rules_folds,
        min_gain=args.min_gain,
        nll_points=args.nll_points)
    calibrator._validate_params()  # before the model and the rooms load
    labeler = HybridLabeler.from_files(args.model, args.rules, config=config)
    rooms = [room for root in args.data
             for room in load_split(root, args.split, args.cache_dir)][: args.limit]
    model = Path(args.model) if args.model else demo_model_path()
    rules = Path(args.rules) if args.rules else DEFAULT_RULES
    fitted_on = {"data": args.data[0] if len(args.data) == 1 else list(args.data),
                 "split": args.split,
                 "model": str(args.model) if args.model else "bundled",
                 "model_sha256": file_sha256(model),
                 "rules": (str(args.rules) if args.rules else "bundled")
                 if labeler.rules is not None else None,
                 "rules_sha256": file_sha256(rules) if labeler.rules is not None else None,
                 "config": config_to_dict(config)}
    calibrator.fit(labeler, rooms, fitted_on=fitted_on)
    calibrator.calibration_.save(args.out)
    print(format_calibration(calibrator.calibration_.to_dict()))
    print(f"calibration: {args.out} ({calibrator.seconds_:.0f} s)")
    return 0


def format_calibration(data: dict) -> str:
    """Fitted values and the before/after validation figures as plain text."""
    values = data["values"]
    lines = ["fitted: " + "; ".join(f"{section}: " + ", ".join(f"{k}={v}" for k, v in items.items())
                                    for section, items in values.items())]
    before, after = data["validation"]["before"], data["validation"]["after"]
    lines.append(f"{'validation':<16}{'before mIoU':>12}{'after mIoU':>12}"
                 f"{'before oAcc':>12}{'after oAcc':>12}")
    for mode in after["modes"]:
        b, a = before["modes"][mode], after["modes"][mode]
        lines.append(f"{mode:<16}{b['miou']:>12.4f}{a['miou']:>12.4f}{b['oacc']:>12.4f}"
                     f"{a['oacc']:>12.4f}")
    for label, key in (("scene (model)", "oacc_model"), ("scene (rules)", "oacc_rules")):
        lines.append(f"{label:<16}{before['scene'][key]:>12.4f}{after['scene'][key]:>12.4f}")
    for label, key in (("ECE classes", "class"), ("ECE scenes", "scene")):
        lines.append(f"{label:<16}{before['ece'][key]:>12.4f}{after['ece'][key]:>12.4f}")
    if after["ece"].get("scene_final") is not None:
        lines.append(f"{'ECE final scene':<16}{'':>12}{after['ece']['scene_final']:>12.4f}  "
                     "(the corrected scene's posterior)")
    reference = after["ece"]["scene_reference"]
    lines.append(f"(a perfectly calibrated model with the fitted scene confidences: ECE "
                 f"{reference['mean']:.4f} on average, {reference['p95']:.4f} at the "
                 "95th percentile)")
    lines.append(f"rules changed {after['scene']['changed']} scene(s): {after['scene']['fixed']} "
                 f"fixed, {after['scene']['broken']} broken")
    return "\n".join(lines)
