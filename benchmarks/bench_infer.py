"""Speed and memory of whole-scene inference (:func:`hybrid.infer.predict`).

For each cloud size: seconds, points/s, forward samples and the process's peak RSS so
far, with the dual-task model (``--model dual_task_pointnet2``, random weights) or with
a per-point linear model (``--model linear``) that isolates the cost of the inference
machinery itself (features, partitions, batching, averaging, 3-NN interpolation).

    python benchmarks/bench_infer.py                                 # 20k, 100k points
    python benchmarks/bench_infer.py --sizes 1000000 --max-points 100000 --votes 1
    python benchmarks/bench_infer.py --model linear --sizes 1000000  # machinery only
"""

from __future__ import annotations

import hybrid.cli  # noqa: F401  (OMP_WAIT_POLICY=PASSIVE before torch loads, as `hybrid` does)

# isort: split
import argparse
import time

import numpy as np
import torch
from _common import peak_rss_mb

from hybrid.data.cloud import LabeledCloud
from hybrid.infer import predict


class Linear(torch.nn.Module):
    """Per-point linear class logits and constant scene logits (nearly free)."""

    def __init__(self, in_channels: int = 6) -> None:
        super().__init__()
        self.lin = torch.nn.Linear(3 + in_channels, 15)
        self.scene = torch.nn.Parameter(torch.zeros(6))
        self.config = {"in_channels": in_channels}

    def forward(self, points: torch.Tensor) -> dict:
        return {"seg_logits": self.lin(points), "scene_logits": self.scene.expand(len(points), 6)}


def room(n: int, seed: int = 0) -> LabeledCloud:
    rng = np.random.default_rng(seed)
    return LabeledCloud(xyz=rng.uniform([0, 0, 0], [8, 6, 3], (n, 3)),
                        rgb=rng.integers(0, 256, (n, 3)))




def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20_000, 100_000])
    parser.add_argument("--model", choices=["dual_task_pointnet2", "linear"],
                        default="dual_task_pointnet2")
    parser.add_argument("--votes", type=int, default=3)
    parser.add_argument("--n-points", type=int, default=4096)
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--max-points", type=int, default=None)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args(argv)
    torch.manual_seed(0)
    if args.model == "linear":
        model = Linear()
    else:
        from hybrid.models.registry import build_model

        model = build_model({"type": args.model, "in_channels": 6})
    model = model.to(args.device).eval()
    print(f"# predict: model={args.model} votes={args.votes} n_points={args.n_points} "
          f"batch={args.batch_size} max_points={args.max_points} device={args.device} "
          f"threads={torch.get_num_threads()}")
    print(f"{'points':>10} {'samples':>8} {'seconds':>9} {'points/s':>11} {'peak RSS MB':>12}")
    for n in args.sizes:
        cloud = room(n)
        tic = time.perf_counter()
        pred = predict(model, cloud, votes=args.votes, n_points=args.n_points,
                       batch_size=args.batch_size, device=args.device,
                       max_points=args.max_points)
        if args.device.startswith("cuda"):
            torch.cuda.synchronize()
        dt = time.perf_counter() - tic
        print(f"{n:>10} {pred.n_samples:>8} {dt:>9.2f} {n / dt:>11,.0f} {peak_rss_mb():>12.0f}",
              flush=True)


if __name__ == "__main__":
    main()
