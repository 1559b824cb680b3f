"""``hybrid synth``: write the synthetic indoor benchmark (or one room as a labeled cloud)."""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

from hybrid.data.taxonomy import SCENE_TYPES
from hybrid.errors import InputError

_EPILOG = """\
examples:
  hybrid synth --out data/synth --rooms 10 --seed 0
      10 rooms per scene (60 in all) in the S3DIS layout + splits.json
  hybrid synth --out data/synth_small --rooms 3 --points 20000 --scanners 1-2
  hybrid synth --one office --seed 7 --out office.ply
      a single room as a labeled PLY (label, instance vertex properties)
  hybrid synth --out data/synth_rgbd --rooms 10 --capture rgbd --yaw random
      hand-held RGB-D captures of rooms turned by a random yaw
  hybrid synth --stats --rooms 10 --points 100000
      measured instances per class and point shares per class in both capture modes

The same seed and knobs always give byte-identical files. Element distributions per
scene, knobs and timings: docs/synthetic.md.
"""


def _scanners(text: str) -> int | tuple[int, int]:
    try:
        if "-" in text:
            lo, hi = text.split("-", 1)
            return int(lo), int(hi)
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a count K or a range LO-HI, got {text!r}") from None


def _room_size(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected W,D or W,D,H in metres (e.g. 6,4.5,2.8), got {text!r}") from None


def _yaw(text: str) -> float | str:
    if text == "random":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an angle in degrees or 'random', got {text!r}") from None


def _split(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected TRAIN,VAL,TEST fractions (e.g. 0.6,0.2,0.2), got {text!r}") from None


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "synth", help="generate the synthetic indoor benchmark (S3DIS layout)",
        description="Generate synthetic rooms of the six scene types (bedroom, conference, "
        "hospital, office, restaurant, parlor) with the 15 element classes, captured by ray "
        "casting (terrestrial scanners, or a hand-held RGB-D camera), and write them in the "
        "S3DIS layout with train/val/test splits.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path,
                        help="output folder (data set), cloud file (with --one) or JSON "
                        "file (with --stats, optional there)")
    parser.add_argument("--rooms", type=int, default=5, metavar="N",
                        help="rooms per scene (default: 5)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default: 0)")
    parser.add_argument("--points", type=int, default=200_000, metavar="P",
                        help="points per room (default: 200000)")
    parser.add_argument("--scanners", type=_scanners, default=(1, 3), metavar="K|LO-HI",
                        help="scanner positions per room, a count or a range (default: 1-3)")
    parser.add_argument("--noise", type=float, default=0.005, metavar="M",
                        help="range noise standard deviation in metres; with --capture "
                        "rgbd the depth noise at 1 m (default: 0.005)")
    parser.add_argument("--room-size", type=_room_size, default=None, metavar="W,D[,H]",
                        help="force the room size in metres (default: drawn per scene)")
    parser.add_argument("--range-falloff", type=float, default=30.0, metavar="R",
                        help="metres at which the return probability falls to 1/e "
                        "(default: 30)")
    parser.add_argument("--capture", choices=("scanner", "rgbd"), default="scanner",
                        help="terrestrial scanners, or a hand-held RGB-D camera walk fused "
                        "into voxels (default: scanner)")
    parser.add_argument("--yaw", type=_yaw, default=0.0, metavar="DEG|random",
                        help="turn every room about the vertical axis by DEG degrees, or "
                        "by a random angle per room (default: 0)")
    parser.add_argument("--views", type=int, default=60, metavar="V",
                        help="depth frames per room with --capture rgbd (default: 60)")
    parser.add_argument("--even", type=float, default=0.7, metavar="E",
                        help="scanner density evening in [0, 1]: 0 keeps the raw angular "
                        "density, 1 spreads points by surface area (default: 0.7)")
    parser.add_argument("--split", type=_split, default=(0.6, 0.2, 0.2), metavar="TR,VA,TE",
                        help="train,val,test fractions per scene (default: 0.6,0.2,0.2)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace a data set (or, with --one, a cloud file) already in --out")
    parser.add_argument("--one", choices=SCENE_TYPES, metavar="SCENE",
                        help="write one room of SCENE to the cloud file --out (.ply, .npz, "
                        "...) instead of a data set")
    parser.add_argument("--stats", action="store_true",
                        help="measure --rooms rooms per scene in both capture modes and "
                        "print instances and point shares per class (Markdown); --out "
                        "FILE.json also saves them")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from hybrid.data.synthetic import generate_room, write_benchmark

    knobs = {"points": args.points, "scanners": args.scanners, "noise": args.noise,
             "room_size": args.room_size, "range_falloff": args.range_falloff,
             "capture": args.capture, "yaw": args.yaw, "views": args.views, "even": args.even}
    started = time.perf_counter()
    if args.stats:
        from hybrid.data.synthetic.stats import room_statistics, statistics_tables
        from hybrid.fileio import write_json

        stats = room_statistics(args.rooms, args.seed, **knobs)
        if args.out is not None:
            write_json(args.out, stats)
        print(statistics_tables(stats), end="")
        return 0
    if args.out is None:
        raise InputError("--out is required (a data-set folder, or a cloud file with --one)")
    if args.one:
        from hybrid.data.formats import WRITABLE_EXTENSIONS
        from hybrid.data.io import write_cloud
        from hybrid.fileio import check_output_file

        if args.out.suffix.lower() not in WRITABLE_EXTENSIONS:
            raise InputError(f"--out {args.out}: with --one, give a cloud file name ending in "
                             f"{', '.join(WRITABLE_EXTENSIONS)}")
        check_output_file(args.out, overwrite=args.overwrite)
        cloud = generate_room(args.one, args.seed, **knobs)
        write_cloud(args.out, cloud)
        print(f"wrote {cloud.name} ({len(cloud):,} points, {time.perf_counter() - started:.1f} s)"
              f" to {args.out}")
        return 0
    from hybrid.fileio import check_output_dir

    check_output_dir(args.out)  # a file, or a path under one, is refused before any room
    out = write_benchmark(args.out, args.rooms, args.seed, args.split, overwrite=args.overwrite,
                          **knobs)
    config = json.loads((out / "synth_config.json").read_text())
    splits = json.loads((out / "splits.json").read_text())
    rooms = config["rooms"]
    elapsed = time.perf_counter() - started
    points = sum(r["points"] for r in rooms)
    per_scene = Counter(r["scene"] for r in rooms)
    print(f"wrote {len(rooms)} rooms ({len(per_scene)} scenes x {args.rooms}) to {out}")
    print("  splits: " + ", ".join(f"{name} {len(ids)}" for name, ids in splits.items()))
    print(f"  points: {points:,} ({points // len(rooms):,} per room)")
    print(f"  time:   {elapsed:.1f} s ({elapsed / len(rooms):.2f} s per room)")
    return 0
