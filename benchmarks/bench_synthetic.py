"""Speed and memory of the synthetic room generator (``hybrid.data.synthetic``).

For each size, one room per scene type is generated in a fresh subprocess (so the peak
RSS is that of the size alone): generation time (layout + meshes + ray casting +
shading), points per second, the time to write the room in the S3DIS layout (text,
optional) and the subprocess's peak RSS.

    python benchmarks/bench_synthetic.py                       # 200k, 1M, 4M points
    python benchmarks/bench_synthetic.py --sizes 20000 200000 --scenes office --write
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import peak_rss_mb


def _measure(points: int, scene: str, write: bool, seed: int) -> dict:
    from hybrid.data.loaders.s3dis import write_s3dis_room
    from hybrid.data.synthetic import generate_room

    generate_room(scene, seed, points=1000)  # imports, Embree start-up
    started = time.perf_counter()
    cloud = generate_room(scene, seed, points=points)
    generate_s = time.perf_counter() - started
    write_s = None
    if write:
        with tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter()
            write_s3dis_room(Path(tmp) / f"{cloud.name}", cloud)
            write_s = time.perf_counter() - started
    peak_mib = peak_rss_mb()
    return {"scene": scene, "points": len(cloud), "generate_s": generate_s,
            "write_s": write_s, "peak_rss_mib": peak_mib}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200_000, 1_000_000, 4_000_000])
    parser.add_argument("--scenes", nargs="+", default=["bedroom", "conference", "hospital",
                                                         "office", "restaurant", "parlor"])
    parser.add_argument("--write", action="store_true", help="also time write_s3dis_room")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--child", nargs=2, metavar=("POINTS", "SCENE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(_measure(int(args.child[0]), args.child[1], args.write, args.seed)))
        return

    print(f"{'scene':<11} {'points':>10} {'generate s':>11} {'Mpts/s':>7} {'write s':>8} "
          f"{'peak RSS MiB':>13}")
    for size in args.sizes:
        for scene in args.scenes:
            cmd = [sys.executable, __file__, "--child", str(size), scene, "--seed", str(args.seed)]
            cmd += ["--write"] if args.write else []
            row = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True)
                             .stdout.strip().splitlines()[-1])
            write = f"{row['write_s']:.2f}" if row["write_s"] is not None else "-"
            print(f"{row['scene']:<11} {row['points']:>10,} {row['generate_s']:>11.2f} "
                  f"{row['points'] / row['generate_s'] / 1e6:>7.2f} {write:>8} "
                  f"{row['peak_rss_mib']:>13.0f}", flush=True)


if __name__ == "__main__":
    main()
