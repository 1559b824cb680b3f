"""`hybrid evaluate`: score a checkpoint on every point of every room of a split
(:func:`hybrid.engine.evaluate.evaluate_checkpoint`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid.engine.precision import MATMUL_PRECISIONS
from hybrid.errors import InputError
from hybrid.fileio import check_input_file, check_output_file

#: Data set layouts --format accepts (hybrid.data.loaders.DATASET_FORMATS, which imports
#: the loaders; kept equal by a test)
DATASET_FORMATS: tuple[str, ...] = ("s3dis", "scannet", "matterport", "plyfolder")

#: How `hybrid evaluate --confusion` prints the matrices.
CONFUSION_STYLES: tuple[str, ...] = ("percent", "counts", "none")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="score a checkpoint on a split of a labelled data set",
        description="Predict every point of every room of SPLIT with whole-scene voting "
        "(hybrid.infer.predict) and print point-level segmentation oAcc/mAcc/mIoU, a "
        "per-class table (IoU, accuracy, points) and the confusion matrix (rows = truth), "
        "and scene oAcc/mIoU with its confusion matrix; --out writes the full report "
        "(confusion matrices as counts and row percentages, per-room results) as JSON.",
    )
    parser.add_argument("--checkpoint", required=True, metavar="CKPT",
                        help="checkpoint written by `hybrid train` (best.pt, last.pt, ...)")
    parser.add_argument("--data", required=True, metavar="DIR",
                        help="labelled data folder: S3DIS layout, ScanNet scans, Matterport3D "
                        "regions or a PLY folder, with its splits (splits.json; ScanNet also "
                        "scannetv2_<split>.txt); docs/datasets.md")
    parser.add_argument("--format", dest="data_format", default="auto",
                        choices=("auto", *DATASET_FORMATS),
                        help="layout of --data (default: detected from its files)")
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
    parser.add_argument("--confusion", choices=CONFUSION_STYLES, default="percent",
                        help="print the confusion matrices as row percentages (each true "
                        "class's points over the predicted classes), counts, or not at all "
                        "(default: percent)")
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
    for name in ("votes", "n_points", "batch_size", "max_points"):
        if params.get(name) is not None and params[name] < 1:
            raise InputError(f"--{name.replace('_', '-')} must be >= 1, got {params[name]}")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    report = evaluate_checkpoint(args.checkpoint, args.data, args.split, out=args.out,
                                 device=args.device, cache_dir=args.cache_dir,
                                 data_format=args.data_format, **params)
    print(format_report(report, confusion=args.confusion))
    if args.out:
        print(f"report: {args.out}")
    return 0


def format_report(report: dict, confusion: str = "percent") -> str:
    """The printed summary of an evaluation report.

    Parameters
    ----------
    report : dict
        As returned by :func:`hybrid.engine.evaluate.evaluate_checkpoint`.
    confusion : {"percent", "counts", "none"}, default="percent"
        How the confusion matrices are shown (rows = truth, columns = prediction; only
        classes present in the truth or the prediction).
    """
    lines = [f"{report['split']}: {len(report['rooms'])} rooms, {report['points']} points, "
             f"{report['seconds']:.1f} s"]
    for task, title in (("seg", "segmentation"), ("scene", "scene")):
        if task not in report:
            continue
        scores = report[task]
        lines.append(f"{title:<13} oAcc {scores['oacc']:.4f}  mAcc {scores['macc']:.4f}  "
                     f"mIoU {scores['miou']:.4f}")
        if task == "seg":
            lines += _class_table(scores)
        if confusion != "none":
            lines += _confusion_lines(scores, confusion, "points" if task == "seg" else "rooms")
    return "\n".join(lines)


def _class_table(scores: dict) -> list[str]:
    # classes absent from truth and prediction have no scores: left out
    rows = [f"  {'class':<12} {'IoU':>6} {'acc':>6} {'points':>10}"]
    for name in scores["class_names"]:
        iou = scores["iou"][name]
        if iou is not None:
            rows.append(f"  {name:<12} {iou:6.4f} {scores['acc'][name]:6.4f} "
                        f"{scores['support'][name]:>10}")
    return rows


def _confusion_lines(scores: dict, style: str, items: str) -> list[str]:
    names = scores["class_names"]
    shown = [i for i, name in enumerate(names) if scores["present"][name]]
    matrix = scores["confusion_percent"] if style == "percent" else scores["confusion"]
    unit = f"% of the true class's {items}" if style == "percent" else items
    width = max([6] + [len(str(scores["confusion"][i][j])) + 1 for i in shown for j in shown])
    lines = [f"  confusion (rows = truth, columns = prediction, {unit})",
             f"  {'':<12}" + "".join(f"{names[j][:width - 1]:>{width}}" for j in shown)]
    for i in shown:
        cells = [_cell(matrix[i][j], style) for j in shown]
        lines.append(f"  {names[i]:<12}" + "".join(f"{c:>{width}}" for c in cells))
    return lines


def _cell(value: float, style: str) -> str:
    # "." for none, so the few wrong cells stand out; "<1" keeps small shares visible
    if value == 0:
        return "."
    if style == "percent":
        return "<1" if value < 0.5 else f"{value:.0f}"
    return str(value)
