"""`hybrid evaluate`: score a checkpoint on every point of every room of a split
(:func:`hybrid.engine.evaluate.evaluate_checkpoint`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid.engine.precision import MATMUL_PRECISIONS
from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_file


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="score a checkpoint on a split of a labelled data set",
        description="Predict every point of every room of SPLIT with whole-scene voting "
        "(hybrid.infer.predict) and print point-level segmentation oAcc/mAcc/mIoU with "
        "per-class IoU, and scene oAcc/mIoU; --out writes the full report (confusion "
        "matrices, per-room results) as JSON.",
    )
    parser.add_argument("--checkpoint", required=True, metavar="CKPT",
                        help="checkpoint written by `hybrid train` (best.pt, last.pt, ...)")
    parser.add_argument("--data", required=True, metavar="DIR",
                        help="data folder (S3DIS layout with splits.json)")
    parser.add_argument("--split", default="test", help="split to score (default: test)")
    parser.add_argument("--votes", type=int, default=3,
                        help="random partitions of each room, each predicted (default: 3)")
    parser.add_argument("--n-points", type=int, default=None,
                        help="points per forward sample (default: the training sample size)")
    parser.add_argument("--batch-size", type=int, default=8, help="samples per forward pass")
    parser.add_argument("--max-points", type=int, default=None,
                        help="predict at most this many points per room and interpolate the "
                        "rest (default: predict every point)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random partitions")
    parser.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:K")
    parser.add_argument("--matmul-precision", choices=MATMUL_PRECISIONS, default="highest",
                        help="float32 matrix-product precision (medium: bfloat16 products, "
                        "faster on CPUs with AMX; default: highest)")
    parser.add_argument("--cache-dir", default=None, help="cache parsed rooms here (npz)")
    parser.add_argument("--out", default=None, metavar="FILE", help="write the JSON report")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from hybrid.engine.distributed import resolve_device
    from hybrid.engine.evaluate import evaluate_checkpoint

    # refused before the rooms are read
    check_input_file(args.checkpoint, "--checkpoint", " (e.g. DIR/best.pt)")
    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data} is not a folder; give the data set root "
                         "(S3DIS layout with splits.json)")
    resolve_device(args.device)
    if args.out is not None:
        check_output_file(args.out, [args.checkpoint])

    params = {"votes": args.votes, "batch_size": args.batch_size, "seed": args.seed,
              "max_points": args.max_points, "matmul_precision": args.matmul_precision}
    if args.n_points is not None:
        params["n_points"] = args.n_points
    report = evaluate_checkpoint(args.checkpoint, args.data, args.split, out=args.out,
                                 device=args.device, cache_dir=args.cache_dir, **params)
    print(format_report(report))
    if args.out:
        print(f"report: {args.out}")
    return 0


def format_report(report: dict) -> str:
    """The printed summary of an evaluation report."""
    lines = [f"{report['split']}: {len(report['rooms'])} rooms, {report['points']} points, "
             f"{report['seconds']:.1f} s"]
    if "seg" in report:
        seg = report["seg"]
        lines.append(f"segmentation  oAcc {seg['oacc']:.4f}  mAcc {seg['macc']:.4f}  "
                     f"mIoU {seg['miou']:.4f}")
        lines += [f"  {name:<12} IoU {iou:.4f}" for name, iou in seg["iou"].items()
                  if iou is not None]
    if "scene" in report:
        scene = report["scene"]
        lines.append(f"scene         oAcc {scene['oacc']:.4f}  mAcc {scene['macc']:.4f}  "
                     f"mIoU {scene['miou']:.4f}")
    return "\n".join(lines)
