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
* ``dual``, ``dual-bf16`` -- the training step of the dual-task model beside that of
  ``pointnet2_seg_msg`` (fast path, float32 / medium precision), both in one process,
  alternating step by step so both see the same load; prints both medians (at least 5
  steps) and the median of the per-pair ratios dual / seg, in wall time and in process
  CPU time (all threads: the work done, which moves less than wall time when other
  processes share the cores).

Inputs (``--data``): ``cube`` (uniform in [-1, 1]^3; most small-radius ball rows are
padding) or ``room`` (samples of synthetic rooms through the data pipeline's inputs).

Passes: ``forward`` (training mode, with autograd, + loss), ``step`` (forward, backward,
Adam step), ``infer`` (eval mode, no grad). Every (mode, batch, pass) runs in its own
subprocess so each peak RSS is its own; times are the median over ``--repeats`` after
``--warmup`` untimed steps. ``infer_room`` times :func:`hybrid.infer.predict` on a
synthetic 1M-point room.

    python benchmarks/bench_model.py                       # B = 8, 24; N = 4096; all modes
    python benchmarks/bench_model.py --quick               # small sizes while developing
    python benchmarks/bench_model.py --modes fast --batches 8 --passes step
    python benchmarks/bench_model.py --modes dual --batches 8 --repeats 7 --infer-points 0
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
#: ``dual`` modes: the dual-task step beside the segmentation baseline's, alternating in
#: one process (mode -> float32 matmul precision; the fast CPU path).
COMPARE_MODES = {"dual": "highest", "dual-bf16": "medium"}
COMPARED = ("dual_task_pointnet2", "pointnet2_seg_msg")
DATA = ("cube", "room")




def sample_inputs(batch: int, n_points: int, data: str = "cube", seed: int = 0,
                  channels: int = 6) -> torch.Tensor:
    """Network inputs (B, N, 3 + channels): xyz then the feature channels.

    ``cube``: xyz uniform in [-1, 1]^3, features uniform in [0, 1) (volume-filling: most
    balls of the small radii hold a few points and are padding). ``room``: N random
    points of synthetic rooms (20k points, the six scene types in turn) through the
    data pipeline's default inputs (unit-ball room coordinates, rgb, room xyz): surface
    points, fuller balls.
    """
    g = torch.Generator().manual_seed(seed)
    if data == "cube":
        return torch.cat([torch.rand(batch, n_points, 3, generator=g) * 2 - 1,
                          torch.rand(batch, n_points, channels, generator=g)], -1)
    from hybrid.data.synthetic.benchmark import generate_room
    from hybrid.engine.dataset import InputSpec, room_inputs

    if InputSpec().n_channels != channels:
        raise SystemExit(f"--data room gives the pipeline's default {InputSpec().n_channels} "
                         f"feature channels, the model takes {channels}")
    clouds = []
    for i in range(batch):
        room = room_inputs(generate_room(i % 6, seed=seed + i, points=20_000), InputSpec())
        pick = torch.randperm(len(room), generator=g)[:n_points]
        clouds.append(torch.from_numpy(room)[pick])
    return torch.stack(clouds)


class _Trainer:
    """One model, its inputs, random labels and an Adam optimiser: ``run(pass_)``."""

    def __init__(self, model_type: str, batch: int, n_points: int, seed: int = 0,
                 data: str = "cube") -> None:
        torch.manual_seed(seed)
        self.model = build_model({"type": model_type})
        g = torch.Generator().manual_seed(seed + 1)
        self.points = sample_inputs(batch, n_points, data, seed,
                                    self.model.config["in_channels"])
        self.seg = torch.randint(0, self.model.n_classes, (batch, n_points), generator=g)
        self.scene = torch.randint(0, self.model.n_scenes, (batch,), generator=g)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=1e-3, weight_decay=1e-4)

    def run(self, pass_: str) -> None:
        if pass_ == "infer":
            with torch.no_grad():
                self.model.eval()(self.points)
            return
        out = self.model.train()(self.points)
        loss = sum(F.cross_entropy(out[key].transpose(1, 2) if key == "seg_logits" else out[key],
                                   target)
                   for key, target in (("seg_logits", self.seg), ("scene_logits", self.scene))
                   if key in out)
        if pass_ == "step":
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()


def measure(mode: str, batch: int, n_points: int, pass_: str, repeats: int, warmup: int,
            model_type: str = "dual_task_pointnet2", seed: int = 0, data: str = "cube") -> dict:
    """Time one (mode, batch, pass) in this process; returns the figures as a dict."""
    trainer = _Trainer(model_type, batch, n_points, seed, data)
    base_rss = peak_rss_mb()
    times = []
    backend, precision = MODES[mode]
    with ops.use_backend(backend), matmul_precision(precision):
        for i in range(warmup + repeats):
            start = time.perf_counter()
            trainer.run(pass_)
            if i >= warmup:
                times.append(time.perf_counter() - start)
    median = statistics.median(times)
    return {"mode": mode, "batch": batch, "n_points": n_points, "pass": pass_,
            "median_s": median, "min_s": min(times), "points_per_s": batch * n_points / median,
            "peak_rss_mb": peak_rss_mb(), "base_rss_mb": base_rss,
            "threads": torch.get_num_threads()}


def compare(mode: str, batch: int, n_points: int, repeats: int, warmup: int,
            seed: int = 0, data: str = "cube") -> dict:
    """Training steps of the dual-task model and ``pointnet2_seg_msg`` on the same inputs
    in this process, alternating (dual, seg, dual, seg, ...) so that both see the same
    load; medians over ``repeats`` after ``warmup`` untimed pairs, and the median of the
    per-pair ratios."""
    trainers = {name: _Trainer(name, batch, n_points, seed, data) for name in COMPARED}
    wall: dict[str, list[float]] = {name: [] for name in COMPARED}
    cpu: dict[str, list[float]] = {name: [] for name in COMPARED}
    load = os.getloadavg()[0]
    with matmul_precision(COMPARE_MODES[mode]):
        for i in range(warmup + repeats):
            for name, trainer in trainers.items():
                start, start_cpu = time.perf_counter(), time.process_time()
                trainer.run("step")
                if i >= warmup:
                    wall[name].append(time.perf_counter() - start)
                    cpu[name].append(time.process_time() - start_cpu)

    def ratio(times: dict[str, list[float]]) -> float:
        return statistics.median(d / s for d, s in zip(*times.values(), strict=True))

    dual, seg = (wall[name] for name in COMPARED)
    return {"mode": mode, "batch": batch, "n_points": n_points, "data": data,
            "dual_s": statistics.median(dual), "seg_s": statistics.median(seg),
            "ratio": ratio(wall), "dual_cpu_s": statistics.median(cpu[COMPARED[0]]),
            "seg_cpu_s": statistics.median(cpu[COMPARED[1]]), "cpu_ratio": ratio(cpu),
            "dual_times": dual, "seg_times": seg, "peak_rss_mb": peak_rss_mb(),
            "load_start": load, "load_end": os.getloadavg()[0],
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
            "samples": pred.n_samples, "peak_rss_mb": peak_rss_mb(),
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
    parser.add_argument("--modes", nargs="+", choices=[*MODES, *COMPARE_MODES],
                        default=list(MODES),
                        help="timing modes; 'dual' / 'dual-bf16' time the dual-task step "
                             "beside pointnet2_seg_msg's, alternating in one process")
    parser.add_argument("--data", choices=DATA, default="cube",
                        help="inputs: uniform cube (default) or synthetic room samples")
    parser.add_argument("--passes", nargs="+", choices=PASSES, default=["forward", "step"])
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed steps per figure (dual modes: at least 5)")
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
        run = {"infer_room": infer_room, "measure": measure, "compare": compare}[kind]
        print(json.dumps(run(*rest)))
        return 0
    if args.quick:
        args.batches, args.points, args.repeats, args.warmup = [2], 1024, 1, 1
        args.infer_points = min(args.infer_points, 100_000)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average "
          f"{os.getloadavg()[0]:.1f}, THP_MEM_ALLOC_ENABLE={os.environ.get('THP_MEM_ALLOC_ENABLE', '')}, "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '')}")
    results = {}
    timed = [m for m in args.modes if m in MODES]
    if timed:
        print(f"{'mode':10s} {'B':>3s} {'pass':8s} {'median s':>9s} {'min s':>7s} "
              f"{'points/s':>10s} {'peak RSS MB':>12s}")
    for batch in args.batches:
        for pass_ in args.passes if timed else []:
            for mode in timed:
                r = _child(["measure", mode, batch, args.points, pass_, args.repeats,
                            args.warmup, "dual_task_pointnet2", 0, args.data])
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
    for batch in args.batches:
        for mode in [m for m in args.modes if m in COMPARE_MODES]:
            r = _child(["compare", mode, batch, args.points, max(args.repeats, 5), args.warmup,
                        0, args.data])
            print(f"{mode:10s} B={batch:<3d} step (alternating, medians of {len(r['dual_times'])}, "
                  f"{r['data']} inputs, load {r['load_start']:.1f} -> {r['load_end']:.1f}): "
                  f"dual_task_pointnet2 {r['dual_s']:.2f} s, pointnet2_seg_msg {r['seg_s']:.2f} s, "
                  f"ratio {r['ratio']:.2f}x (median of the pairs' ratios); process CPU time "
                  f"{r['dual_cpu_s']:.2f} s vs {r['seg_cpu_s']:.2f} s, ratio "
                  f"{r['cpu_ratio']:.2f}x; peak RSS of both {r['peak_rss_mb']:.0f} MB",
                  flush=True)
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
