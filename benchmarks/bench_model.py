"""Speed and memory of the dual-task PointNet++ on CPU: fast path vs the public port's
dense reference, in one run (a benchmark that prints figures, not a test).

Modes (all run the same model and weights):

* ``fast``  -- the default CPU path: ``cpu`` ops backend (numba FPS, cKDTree ball
  query) and the fused numba ball-MLP kernel.
* ``torch`` -- the ``torch`` ops backend on CPU (batched FPS, cdist/top-k) with plain
  PyTorch modules: what the fused kernel adds on top of fast neighbour search.
* ``dense`` -- the ``dense`` reference backend reproducing the public pure-PyTorch port
  (dense B x S x N distances, full sort, Python-loop FPS) with plain modules.
* ``fast-bf16``, ``dense-bf16`` -- the same under ``matmul_precision="medium"``
  (:mod:`hybrid.engine.precision`): float32 tensors, matrix products in bfloat16 where
  the CPU has AMX / AVX-512 BF16. Speed-ups compare modes of the same precision.

Passes: ``forward`` (training mode, with autograd, + loss), ``step`` (forward, backward,
Adam step), ``infer`` (eval mode, no grad). Every (mode, batch, pass) runs in its own
subprocess so each peak RSS is its own; times are the median over ``--repeats`` after
``--warmup`` untimed steps. ``infer_room`` times :func:`hybrid.infer.predict` on a
synthetic 1M-point room.

    python benchmarks/bench_model.py                       # B = 8, 24; N = 4096; all modes
    python benchmarks/bench_model.py --quick               # small sizes while developing
    python benchmarks/bench_model.py --modes fast --batches 8 --passes step
    THP_MEM_ALLOC_ENABLE=1 python benchmarks/bench_model.py  # huge pages (often faster)

Threads are torch's default (``torch.get_num_threads()``, printed with the load average:
on a shared machine the figures move with the load). OpenMP's wait policy is PASSIVE, as
under the ``hybrid`` command, unless ``OMP_WAIT_POLICY`` is set (ACTIVE: about 25 %
slower steps here).
"""

from __future__ import annotations

import hybrid.cli  # noqa: F401  (OMP_WAIT_POLICY=PASSIVE before torch loads, as `hybrid` does)

# isort: split
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import torch
import torch.nn.functional as F
from _common import peak_rss_mb

from hybrid.engine.precision import matmul_precision
from hybrid.models import build_model, ops

#: mode -> (ops backend, float32 matmul precision)
MODES = {"fast": (None, "highest"), "fast-bf16": (None, "medium"),
         "torch": ("torch", "highest"), "dense": ("dense", "highest"),
         "dense-bf16": ("dense", "medium")}
PASSES = ("forward", "step", "infer")




def measure(mode: str, batch: int, n_points: int, pass_: str, repeats: int, warmup: int,
            model_type: str = "dual_task_pointnet2", seed: int = 0) -> dict:
    """Time one (mode, batch, pass) in this process; returns the figures as a dict."""
    torch.manual_seed(seed)
    model = build_model({"type": model_type})
    g = torch.Generator().manual_seed(seed)
    points = torch.cat([torch.rand(batch, n_points, 3, generator=g) * 2 - 1,
                        torch.rand(batch, n_points, 6, generator=g)], -1)
    seg = torch.randint(0, model.num_classes, (batch, n_points), generator=g)
    scene = torch.randint(0, model.num_scenes, (batch,), generator=g)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-4)
    base_rss = peak_rss_mb()

    def run() -> None:
        if pass_ == "infer":
            with torch.no_grad():
                model.eval()(points)
            return
        out = model.train()(points)
        loss = (F.cross_entropy(out["seg_logits"].transpose(1, 2), seg)
                + F.cross_entropy(out["scene_logits"], scene))
        if pass_ == "step":
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

    times = []
    backend, precision = MODES[mode]
    with ops.use_backend(backend), matmul_precision(precision):
        for i in range(warmup + repeats):
            start = time.perf_counter()
            run()
            if i >= warmup:
                times.append(time.perf_counter() - start)
    median = statistics.median(times)
    return {"mode": mode, "batch": batch, "n_points": n_points, "pass": pass_,
            "median_s": median, "min_s": min(times), "points_per_s": batch * n_points / median,
            "peak_rss_mb": peak_rss_mb(), "base_rss_mb": base_rss,
            "threads": torch.get_num_threads()}


def infer_room(n_points: int = 1_000_000, votes: int = 1, sample_points: int = 4096,
               precision: str = "highest", batch_size: int = 8,
               model_type: str = "dual_task_pointnet2") -> dict:
    """``hybrid.infer.predict`` on a synthetic office of ``n_points`` points (random
    weights: timing only). Every point is predicted ``votes`` times, in samples of
    ``sample_points`` points, ``batch_size`` samples per forward pass."""
    from hybrid.data.synthetic.benchmark import generate_room
    from hybrid.infer import predict

    cloud = generate_room("office", seed=0, points=n_points)
    torch.manual_seed(0)
    model = build_model({"type": model_type}).eval()
    start = time.perf_counter()
    pred = predict(model, cloud, votes=votes, n_points=sample_points, batch_size=batch_size,
                   matmul_precision=precision)
    seconds = time.perf_counter() - start
    return {"n_points": len(cloud.xyz), "votes": votes, "batch_size": batch_size,
            "precision": precision,
            "seconds": seconds, "points_per_s": len(cloud.xyz) / seconds,
            "samples": pred.num_samples, "peak_rss_mb": peak_rss_mb(),
            "threads": torch.get_num_threads()}


def _child(args: list[str]) -> dict:
    """Run ``--child <json>`` in a fresh interpreter and return its JSON answer."""
    proc = subprocess.run([sys.executable, __file__, "--child", json.dumps(args)],
                          capture_output=True, text=True, env=os.environ.copy())
    if proc.returncode:
        raise RuntimeError(f"benchmark child {args} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batches", type=int, nargs="+", default=[8, 24])
    parser.add_argument("--points", type=int, default=4096, help="points per sample")
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES))
    parser.add_argument("--passes", nargs="+", choices=PASSES, default=["forward", "step"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--infer-points", type=int, default=1_000_000,
                        help="points of the room for hybrid.infer (0: skip)")
    parser.add_argument("--votes", type=int, default=1)
    parser.add_argument("--quick", action="store_true",
                        help="B=2, N=1024, 1 repeat, 100k-point room")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        kind, *rest = json.loads(args.child)
        print(json.dumps(infer_room(*rest) if kind == "infer_room" else measure(*rest)))
        return 0
    if args.quick:
        args.batches, args.points, args.repeats, args.warmup = [2], 1024, 1, 1
        args.infer_points = min(args.infer_points, 100_000)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average "
          f"{os.getloadavg()[0]:.1f}, THP_MEM_ALLOC_ENABLE={os.environ.get('THP_MEM_ALLOC_ENABLE', '')}, "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '')}")
    print(f"{'mode':10s} {'B':>3s} {'pass':8s} {'median s':>9s} {'min s':>7s} {'points/s':>10s} "
          f"{'peak RSS MB':>12s}")
    results = {}
    for batch in args.batches:
        for pass_ in args.passes:
            for mode in args.modes:
                r = _child(["measure", mode, batch, args.points, pass_, args.repeats,
                            args.warmup])
                results[mode, batch, pass_] = r
                print(f"{mode:10s} {batch:3d} {pass_:8s} {r['median_s']:9.2f} {r['min_s']:7.2f} "
                      f"{r['points_per_s']:10.0f} {r['peak_rss_mb']:12.0f}", flush=True)
    for (mode, batch, pass_), r in results.items():
        if mode.startswith("fast"):
            continue
        ref = "fast-bf16" if mode.endswith("-bf16") else "fast"
        fast = results.get((ref, batch, pass_))
        if fast:
            print(f"speed-up {ref} vs {mode:10s} B={batch:<3d} {pass_:8s} "
                  f"{r['median_s'] / fast['median_s']:5.1f}x")
    if args.infer_points:
        for mode in [m for m in ("fast", "fast-bf16") if m in args.modes] or ["fast"]:
            r = _child(["infer_room", args.infer_points, args.votes, args.points, MODES[mode][1]])
            print(f"hybrid.infer.predict ({r['precision']}): {r['n_points']} points, "
                  f"votes={r['votes']}, {r['samples']} samples of {args.points}: "
                  f"{r['seconds']:.1f} s, {r['points_per_s']:.0f} points/s, "
                  f"peak RSS {r['peak_rss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
