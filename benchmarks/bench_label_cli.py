"""What the user waits for: the whole `hybrid label ROOM --out DIR` process, per stage.

For each size a synthetic office is generated once (`hybrid synth --one office`, kept in
--data so later runs reuse it) and labeled by the `hybrid` command in a child process.
The child's own resource usage (os.wait4) gives its user+sys CPU seconds and peak RSS;
the JSON report it writes gives the stages: ``read``, the pipeline's ``inference`` and
``segmentation`` (each alone; they run side by side, so ``prepare`` gives the wall time
of both), ``labeling`` and ``rules``, and ``write`` (labeled cloud, config, PNG views);
``start-up`` is the rest of the wall time (interpreter, imports of torch, numba,
scikit-learn..., loading the model and rules, writing the report). Targets: 1M points
<= 12 s wall on 2 cores, peak RSS <= 2 GB.

On a shared machine wall time follows the load, CPU time much less; the ``steal %``
column is the share of the machine's CPU time the hypervisor gave to other guests during
each run (Linux), so contended runs can be told apart. Give --base a
checkout of another revision to alternate runs of the two trees (A B A B ...), so that
both see the same load. Each tree first labels a small room untimed, so numba's caches
are filled as they are after installation's first run.

    python benchmarks/bench_label_cli.py                         # 200k and 1M, 3 runs each
    python benchmarks/bench_label_cli.py --sizes 1000000 --repeat 5 --base /tmp/main
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import cpu_counters, steal_percent

#: Report stages shown, in the order the process runs them.
STAGES = ("read", "inference", "segmentation", "prepare", "labeling", "rules", "write")
#: The stages that follow one another: their sum and start-up make the wall time.
SEQUENTIAL_STAGES = ("read", "prepare", "labeling", "rules", "write")
WARMUP_POINTS = 20_000


def hybrid_command() -> list[str]:
    """The installed `hybrid` script of this interpreter, else ``python -m``."""
    script = shutil.which("hybrid", path=os.path.dirname(sys.executable))
    return [script] if script else [sys.executable, "-m", "hybrid.cli.main"]


def tree_env(tree: Path | None) -> dict[str, str]:
    """Environment importing ``hybrid`` (and segmentation, mrf, rules) from ``tree``."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep)
    return env


def room(data: Path, points: int) -> Path:
    """A synthetic office of ``points`` points in ``data``, generated on first use."""
    path = data / f"office_{points}.ply"
    if not path.is_file():
        subprocess.run([*hybrid_command(), "--quiet", "synth", "--one", "office", "--points",
                        str(points), "--out", str(path)], check=True)
    return path


def label_once(path: Path, env: dict[str, str]) -> dict:
    """Run `hybrid label` on ``path`` in a child; its wall, CPU, peak RSS and stages."""
    with tempfile.TemporaryDirectory(prefix="bench_label_") as out:
        counters = cpu_counters()
        clock = time.perf_counter()
        child = subprocess.Popen([*hybrid_command(), "--quiet", "label", str(path), "--out", out],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(child.pid, 0)  # this child's own rusage, not all children's
        wall = time.perf_counter() - clock
        steal = steal_percent(counters, cpu_counters())
        child.returncode = os.waitstatus_to_exitcode(status)
        errors = child.stderr.read().decode()
        child.stderr.close()
        if child.returncode:
            raise RuntimeError(f"hybrid label {path} failed ({child.returncode}): {errors}")
        report = json.loads((Path(out) / f"{path.name.split('.')[0]}.report.json").read_text())
    timings = report["timings"]
    stages = {stage: timings.get(stage, 0.0) for stage in STAGES}
    if "prepare" not in timings:  # a tree that ran the two stages one after the other
        stages["prepare"] = stages["inference"] + stages["segmentation"]
    stages["start-up"] = wall - sum(stages[stage] for stage in SEQUENTIAL_STAGES)
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime,
            "peak_mb": usage.ru_maxrss / 1024, "stages": stages, "steal": steal,
            "miou": (report["metrics"] or {}).get("miou")}


def print_row(name: str, points: int, run: dict) -> None:
    stages = " ".join(f"{run['stages'][s]:>8.2f}" for s in ("start-up", *STAGES))
    print(f"{name:>6} {points:>9} {run['wall']:>7.2f} {run['cpu']:>7.2f} {run['peak_mb']:>8.0f} "
          f"{stages} {points / run['wall']:>9.0f} {_percent(run['steal']):>7}", flush=True)


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200_000, 1_000_000])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per size and tree")
    parser.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "bench_label_cli",
                        help="folder of the generated rooms (reused when present)")
    parser.add_argument("--base", type=Path,
                        help="another checkout to compare with, run alternately")
    args = parser.parse_args()
    args.data.mkdir(parents=True, exist_ok=True)
    trees = {"this": tree_env(Path(__file__).resolve().parents[1])}
    if args.base is not None:
        trees["base"] = tree_env(args.base.resolve())
    warmup = room(args.data, WARMUP_POINTS)
    for env in trees.values():
        label_once(warmup, env)
    print(f"== `hybrid label ROOM --out DIR` on {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}: seconds, peak RSS in MB")
    print(f"{'tree':>6} {'points':>9} {'wall':>7} {'cpu':>7} {'peak MB':>8} "
          + " ".join(f"{s:>8}" for s in ("start-up", *STAGES)) + f" {'pts/s':>9} {'steal %':>7}")
    for points in args.sizes:
        path = room(args.data, points)
        runs: dict[str, list[dict]] = {name: [] for name in trees}
        for _ in range(args.repeat):
            for name, env in trees.items():
                runs[name].append(label_once(path, env))
                print_row(name, points, runs[name][-1])
        for name, done in runs.items():
            print(f"{name:>6} {points:>9} median wall {statistics.median(r['wall'] for r in done):.2f}"
                  f" s, cpu {statistics.median(r['cpu'] for r in done):.2f} s, peak "
                  f"{max(r['peak_mb'] for r in done):.0f} MB, mIoU {done[-1]['miou']}")


if __name__ == "__main__":
    main()
