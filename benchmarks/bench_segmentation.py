"""Speed, memory and quality of the region-growing oversegmentation on synthetic rooms.

For every size, the room is generated here (not timed), saved to a temporary file and
segmented in a fresh subprocess, so that the peak RSS is the segmentation's own (plus
the loaded cloud, reported separately). The subprocess first runs a tiny warm-up
cloud, so numba's cache loading is not counted in the stage times.

Prints, for the fastest of ``--repeat`` runs, per-stage wall time (thinning, neighbors,
filter, normals, growing, merging, graph), total, CPU time (> wall when threads help; < wall
when the machine is shared), points/s, peak RSS, segment count, ASA against the class
labels, the share of points the sparse filter kept, and the share the paper's filter
(40 neighbours within 1 cm) would keep.

    python benchmarks/bench_segmentation.py                       # 100k, 1M, 4M
    python benchmarks/bench_segmentation.py --sizes 20000 100000  # quick
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import peak_rss_mb


def child(path: str, preset: str, repeat: int) -> None:
    """Segment the cloud saved at ``path`` ``repeat`` times; print one JSON line with the
    figures of the fastest run (the machine may be shared: the minimum is the steadiest)."""
    from segmentation import RegionGrowing, achievable_segmentation_accuracy, sparse_filter

    data = np.load(path)
    xyz, rgb, labels = data["xyz"], data["rgb"], data["labels"]
    rng = np.random.default_rng(0)
    RegionGrowing(preset="auto").segment(rng.random((2000, 3)), rng.integers(0, 255, (2000, 3)))
    loaded_mb = peak_rss_mb()
    best = None
    for _ in range(repeat):
        estimator = RegionGrowing(preset=preset)
        cpu = time.process_time()
        seg = estimator.segment(xyz, rgb)
        cpu = time.process_time() - cpu
        if best is None or estimator.timings_["total"] < best[0].timings_["total"]:
            best = estimator, cpu
    estimator, cpu = best
    seg = estimator.segmentation_
    peak_mb = peak_rss_mb()
    paper_kept = float(sparse_filter(xyz, 40, 0.01).mean()) if len(xyz) <= 1_000_000 else None
    print(json.dumps({
        "points": len(xyz), "timings": estimator.timings_, "cpu": cpu,
        "loaded_mb": loaded_mb, "peak_mb": peak_mb, "segments": seg.n_segments,
        "asa": achievable_segmentation_accuracy(seg.point_segment, labels),
        "kept": float(seg.assigned.mean()), "paper_kept": paper_kept,
        "sparse_radius": estimator.params_["sparse_radius"],
    }))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000, 4_000_000])
    parser.add_argument("--scene", default="office", help="synthetic scene type (office)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="auto", choices=("auto", "paper"))
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs per size; the fastest is reported (default 3)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.preset, args.repeat)
        return

    from hybrid.data.synthetic import generate_room

    stages = ("thinning", "neighbors", "filter", "normals", "growing", "merging", "graph")
    header = (f"{'points':>9} " + " ".join(f"{s:>9}" for s in stages)
              + f" {'total s':>8} {'cpu s':>7} {'Mpts/s':>7} {'us/pt':>6} {'RSS MB':>7}"
              f" {'cloud MB':>8} {'segments':>8} {'seg/pt %':>8} {'ASA':>7} {'kept %':>7}"
              f" {'paper kept %':>12}")
    print(f"scene {args.scene}, seed {args.seed}, preset {args.preset}, "
          f"fastest of {args.repeat} runs per size")
    print(header)
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            cloud = generate_room(args.scene, args.seed, points=n)
            path = Path(tmp) / f"room_{n}.npz"
            np.savez(path, xyz=cloud.xyz, rgb=cloud.rgb, labels=cloud.labels)
            del cloud
            run = subprocess.run([sys.executable, __file__, "--child", str(path),
                                  "--preset", args.preset, "--repeat", str(args.repeat)],
                                 capture_output=True, text=True, check=False)
            if run.returncode != 0:
                print(f"{n:>9} failed: {run.stderr.strip().splitlines()[-1]}")
                continue
            r = json.loads(run.stdout.strip().splitlines()[-1])
            t = r["timings"]
            paper = "-" if r["paper_kept"] is None else f"{100 * r['paper_kept']:.1f}"
            print(f"{r['points']:>9} " + " ".join(f"{t[s]:>9.3f}" for s in stages)
                  + f" {t['total']:>8.2f} {r['cpu']:>7.2f} {r['points'] / t['total'] / 1e6:>7.2f}"
                  f" {1e6 * t['total'] / r['points']:>6.2f} {r['peak_mb']:>7.0f}"
                  f" {r['loaded_mb']:>8.0f} {r['segments']:>8} "
                  f"{100 * r['segments'] / r['points']:>8.3f} {r['asa']:>7.4f}"
                  f" {100 * r['kept']:>7.2f} {paper:>12}", flush=True)


if __name__ == "__main__":
    main()
