"""`hybrid ablate`: the four labelings and the scene with/without rules on a split."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid.cli.pipeline_options import add_pipeline_options, pipeline_config, pipeline_inputs


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from hybrid.pipeline import MODES

    parser = subparsers.add_parser(
        "ablate", help="score the four labelings and the rules on a labeled split",
        description="Label every room of a split (S3DIS layout with splits.json, e.g. from "
        "`hybrid synth`) once, derive the point-argmax, segment-argmax, segment-MRF and "
        "voxel-MRF labelings ([DetSMRF] Table 2) and score them (oAcc, mAcc, mIoU, micro and "
        "macro F), plus scene accuracy of the model alone and with the rules ([Dual-task]).")
    parser.add_argument("--data", required=True, help="data set root (S3DIS layout)")
    parser.add_argument("--split", default="test", help="split to score (default test)")
    parser.add_argument("--modes", default=",".join(MODES),
                        help=f"comma-separated modes (default {','.join(MODES)})")
    parser.add_argument("--limit", type=int, help="score only the first N rooms")
    parser.add_argument("--cache-dir", help="cache for parsed rooms (npz)")
    parser.add_argument("--out", type=Path, help="also write the scores as JSON")
    parser.add_argument("--compare", metavar="CALIBRATION",
                        help="also score the same inference and segmentation with this "
                             "calibration (a file, auto or none), e.g. --compare none for "
                             "before/after figures of the calibration")
    add_pipeline_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hybrid.engine.dataset import load_split
    from hybrid.errors import InputError
    from hybrid.fileio import check_output_file, write_json
    from hybrid.pipeline import MODES, HybridLabeler
    from hybrid.pipeline.ablation import evaluate_modes, format_table

    config = pipeline_config(args)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if not modes:
        raise InputError(f"--modes {args.modes!r} names no mode; give one or more of "
                         f"{', '.join(MODES)}, comma-separated")
    if args.limit is not None and args.limit < 1:
        raise InputError(f"--limit must be >= 1, got {args.limit}")
    if args.out is not None:  # refused before any room is labeled
        compare = [args.compare] if args.compare not in (None, "auto", "none") else []
        check_output_file(args.out, [*pipeline_inputs(args), *compare])
    labeler = HybridLabeler.from_files(args.model, args.rules, config=config)
    other = None
    if args.compare is not None:
        args.calibration = args.compare
        other = HybridLabeler(labeler.model, labeler.rules, config=pipeline_config(args))
    rooms = load_split(args.data, args.split, args.cache_dir)[: args.limit]
    if other is None:
        report = evaluate_modes(labeler, rooms, modes)
    else:
        # one inference and segmentation per room serve both calibrations
        prepared = [labeler.prepare(room) for room in
                    tqdm(rooms, desc="inference + segmentation", unit="room", disable=None)]
        report = evaluate_modes(labeler, rooms, modes, prepared=prepared)
        report["compare"] = evaluate_modes(other, rooms, modes, prepared=prepared)
        print(f"== calibration {other.config.calibration.file}")
        print(format_table(report["compare"]))
        print(f"== calibration {labeler.config.calibration.file}")
    print(format_table(report))
    if args.out:
        write_json(args.out, {**report, "data": args.data, "split": args.split})
    return 0
