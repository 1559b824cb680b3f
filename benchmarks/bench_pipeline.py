"""End-to-end speed and memory of `hybrid label` defaults, and the ablation accuracy.

1. Timing: for each size a synthetic office is generated (not timed) and labeled in a
   fresh subprocess with the bundled model and rules and the default configuration, so
   the peak RSS is the pipeline's own. Prints per-stage seconds, total, points/s and
   peak RSS. Targets: 1M points in <= 30 s, peak RSS <= 4 GB. The whole `hybrid label`
   command (start-up, reading, writing included) is timed by benchmarks/bench_label_cli.py.
2. Accuracy: the four labelings (point argmax, segment argmax, segment MRF, voxel MRF)
   and scene oAcc with and without rules on the test split of the synthetic benchmark
   the demo model was trained on (regenerated deterministically from the command in
   hybrid/assets/demo_model.json unless --data is given).

    python benchmarks/bench_pipeline.py                          # 200k and 1M, accuracy
    python benchmarks/bench_pipeline.py --sizes 1000000 --no-accuracy
"""

from __future__ import annotations

import hybrid.cli  # noqa: F401  (OMP_WAIT_POLICY=PASSIVE before torch loads, as `hybrid` does)

# isort: split
import argparse
import json
import subprocess
import sys
import tempfile
import time

from _common import peak_rss_mb


def child(size: int) -> None:
    """Label one synthetic office of ``size`` points; print one JSON line of figures."""
    import warnings

    from hybrid.data.synthetic import generate_room
    from hybrid.pipeline import HybridLabeler

    warnings.filterwarnings("ignore")
    cloud = generate_room("office", 11, points=size)
    labeler = HybridLabeler.from_files()
    labeler.label(generate_room("office", 12, points=20_000))  # warm-up: numba caches, threads
    start_rss = peak_rss_mb()
    clock = time.perf_counter()
    result = labeler.label(cloud)
    wall = time.perf_counter() - clock
    report = result.to_report(cloud)
    print(json.dumps({"points": size, "wall": wall, "timings": result.timings,
                      "peak_mb": peak_rss_mb(),
                      "before_mb": start_rss, "segments": result.n_segments,
                      "miou": report["metrics"]["miou"], "oacc": report["metrics"]["oacc"],
                      "scene": report["scene"]["corrected"]}))


def timing(sizes: list[int]) -> None:
    print("== end-to-end `hybrid label` defaults (bundled model, segment_mrf, rules)")
    print(f"{'points':>9} {'total s':>8} {'infer':>7} {'segment':>8} {'label':>7} {'rules':>6} "
          f"{'pts/s':>9} {'peak MB':>8} {'segs':>6} {'oAcc':>6} {'mIoU':>6}")
    for size in sizes:
        done = subprocess.run([sys.executable, __file__, "--child", str(size)],
                              capture_output=True, text=True, check=True)
        r = json.loads(done.stdout.strip().splitlines()[-1])
        t = r["timings"]
        print(f"{size:>9} {t['total']:>8.2f} {t['inference']:>7.2f} {t['segmentation']:>8.2f} "
              f"{t['labeling']:>7.2f} {t['rules']:>6.3f} {size / t['total']:>9.0f} "
              f"{r['peak_mb']:>8.0f} {r['segments']:>6} {r['oacc']:>6.3f} {r['miou']:>6.3f}")


def accuracy(data: str | None, limit: int | None) -> None:
    from hybrid.engine.dataset import load_split
    from hybrid.infer import demo_model_path
    from hybrid.pipeline import HybridLabeler
    from hybrid.pipeline.ablation import evaluate_modes, format_table

    if data is None:
        meta = json.loads(demo_model_path().with_suffix(".json").read_text())
        synth = next(c for c in meta["commands"] if " synth " in c).split()
        data = tempfile.mkdtemp(prefix="bench_pipeline_")
        args = synth[synth.index("synth") + 1:]
        args[args.index("--out") + 1] = data
        subprocess.run([sys.executable, "-m", "hybrid.cli.main", "--quiet", "synth", *args],
                       check=True)
    rooms = load_split(data, "test")[:limit]
    print(f"== ablation on {len(rooms)} test rooms of {data}")
    clock = time.perf_counter()
    report = evaluate_modes(HybridLabeler.from_files(), rooms)
    print(format_table(report))
    print(f"({time.perf_counter() - clock:.0f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200_000, 1_000_000])
    parser.add_argument("--no-accuracy", action="store_true")
    parser.add_argument("--data", help="benchmark root (default: regenerate the demo's)")
    parser.add_argument("--limit", type=int, help="score only the first N test rooms")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child)
        return
    timing(args.sizes)
    if not args.no_accuracy:
        accuracy(args.data, args.limit)


if __name__ == "__main__":
    main()
