"""Speed, memory and content of the synthetic room generator (``hybrid.data.synthetic``).

For each capture mode and size, one room per scene type is generated in a fresh
subprocess (so the peak RSS is that of the size alone): generation time (layout +
meshes + ray casting or RGB-D frames and fusion + shading), points per second, the time
to write the room in the S3DIS layout (text, optional) and the subprocess's peak RSS.

``--stats`` instead prints the measured content (instances per class, point shares per
class in both capture modes) of ``--rooms`` rooms per scene, the tables of
``docs/synthetic.md`` (the same as ``hybrid synth --stats``).

    python benchmarks/bench_synthetic.py                       # 200k, 1M, 4M points, scanner
    python benchmarks/bench_synthetic.py --sizes 200000 --captures scanner rgbd
    python benchmarks/bench_synthetic.py --sizes 20000 200000 --scenes office --write
    python benchmarks/bench_synthetic.py --stats --rooms 10 --points 100000
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _measure(points: int, scene: str, capture: str, write: bool, seed: int) -> dict:
    from hybrid.data.loaders.s3dis import write_s3dis_room
    from hybrid.data.synthetic import generate_room

    generate_room(scene, seed, points=1000, capture=capture)  # imports, Embree start-up
    started = time.perf_counter()
    cloud = generate_room(scene, seed, points=points, capture=capture)
    generate_s = time.perf_counter() - started
    write_s = None
    if write:
        with tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter()
            write_s3dis_room(Path(tmp) / f"{cloud.name}", cloud)
            write_s = time.perf_counter() - started
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    return {"scene": scene, "capture": capture, "points": len(cloud), "generate_s": generate_s,
            "write_s": write_s, "peak_rss_mib": peak_mib}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200_000, 1_000_000, 4_000_000])
    parser.add_argument("--scenes", nargs="+", default=["bedroom", "conference", "hospital",
                                                         "office", "restaurant", "parlor"])
    parser.add_argument("--captures", nargs="+", default=["scanner"],
                        choices=["scanner", "rgbd"])
    parser.add_argument("--write", action="store_true", help="also time write_s3dis_room")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--stats", action="store_true",
                        help="print instances and point shares per class instead of timings")
    parser.add_argument("--rooms", type=int, default=10, help="rooms per scene (--stats)")
    parser.add_argument("--points", type=int, default=100_000, help="points per room (--stats)")
    parser.add_argument("--child", nargs=3, metavar=("POINTS", "SCENE", "CAPTURE"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(_measure(int(args.child[0]), args.child[1], args.child[2], args.write,
                                  args.seed)))
        return
    if args.stats:
        from hybrid.data.synthetic.stats import room_statistics, statistics_tables

        print(statistics_tables(room_statistics(args.rooms, args.seed, points=args.points)))
        return

    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'capture':<8} {'scene':<11} {'points':>10} {'generate s':>11} {'Mpts/s':>7} "
          f"{'write s':>8} {'peak RSS MiB':>13}")
    for capture in args.captures:
        for size in args.sizes:
            for scene in args.scenes:
                cmd = [sys.executable, __file__, "--child", str(size), scene, capture,
                       "--seed", str(args.seed)]
                cmd += ["--write"] if args.write else []
                row = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True)
                                 .stdout.strip().splitlines()[-1])
                write = f"{row['write_s']:.2f}" if row["write_s"] is not None else "-"
                print(f"{capture:<8} {row['scene']:<11} {row['points']:>10,} "
                      f"{row['generate_s']:>11.2f} {row['points'] / row['generate_s'] / 1e6:>7.2f} "
                      f"{write:>8} {row['peak_rss_mib']:>13.0f}", flush=True)


if __name__ == "__main__":
    main()
