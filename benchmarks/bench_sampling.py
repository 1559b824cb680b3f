"""Whole-room against two-scale sampling of the dual-task model, at equal wall-clock
budgets (a benchmark that prints figures, not a test).

Generates a synthetic set in memory (``--train-per-scene`` training rooms and
``--test-per-scene`` held-out rooms of each of the six scenes, ``--room-points`` points
each, rooms the training never sees), then trains one model per variant for
``--budget`` seconds of wall time each (``TrainConfig.time_limit_s``: the run stops
after the epoch that passes the budget, so every variant gets about the same time, not
the same number of steps), and scores the last weights on every point of the held-out
rooms (:func:`hybrid.engine.evaluate.evaluate`, the inference its sampling implies).

Variants (``--variants``):

``room``                 [Dual-task]'s setting: every sample from the whole room.
``two_scale``            segmentation on 2 m columns, the scene on whole rooms.
``two_scale+balance``    column centres drawn with ``balanced_cbrt`` class weights.
``two_scale+metres``     coordinates in metres (``scale="none"``) instead of the unit ball,
                         so objects and the set-abstraction radii have one size in every
                         room.
``room+features``, ``two_scale+features``, ``two_scale+balance+features``
                         with normals and height inputs, the oriented room frame and
                         colour jitter / dropout (the inputs meant to transfer to scans).

Printed per variant: epochs and optimiser steps reached, seg oAcc / mIoU, the IoU of the
small classes, scene oAcc, training and scoring seconds, peak RSS.

Figures go to stdout, progress bars to stderr.

    python benchmarks/bench_sampling.py                          # 4 min per variant
    python benchmarks/bench_sampling.py --budget 20 --room-points 6000 --train-per-scene 1 \\
        --variants room two_scale                                # does it run?
"""

from __future__ import annotations

import hybrid.cli  # noqa: F401  (OMP_WAIT_POLICY=PASSIVE before torch loads, as `hybrid` does)

# isort: split
import argparse
import os
import resource
import tempfile
import time

import torch

from hybrid.config import config_from_dict
from hybrid.data.synthetic.benchmark import generate_room, room_seed
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.engine.config import TrainConfig
from hybrid.engine.evaluate import evaluate
from hybrid.engine.trainer import Trainer

#: Inputs and augmentation of the "+features" variants.
TRANSFER = {"features": ["rgb", "room_xyz", "normals", "height"], "frame": "oriented",
            "augment": {"color_dropout": 0.2, "brightness": 0.1, "contrast": 0.2,
                        "white_balance": 0.1}}
VARIANTS: dict[str, dict] = {
    "room": {},
    "two_scale": {"sampling": "two_scale"},
    "two_scale+balance": {"sampling": "two_scale", "column_balance": "balanced_cbrt"},
    "two_scale+metres": {"sampling": "two_scale", "scale": "none"},
    "room+features": TRANSFER,
    "two_scale+features": {"sampling": "two_scale", **TRANSFER},
    "two_scale+balance+features": {"sampling": "two_scale", "column_balance": "balanced_cbrt",
                                   **TRANSFER},
}
#: Classes whose IoU is printed: the small objects the whole-room model misses.
SMALL = ("door", "board", "window", "chair", "bookshelf", "pillow", "cushion", "sofa")


def make_rooms(per_scene: int, first: int, points: int, seed: int) -> list:
    """``per_scene`` rooms of every scene, room indices ``first..``, ``points`` each."""
    return [generate_room(s, room_seed(seed, s, k), index=k, points=points)
            for s in range(DEFAULT_TAXONOMY.n_scenes) for k in range(first, first + per_scene)]


def run_variant(name: str, train_rooms: list, test_rooms: list, args: argparse.Namespace) -> dict:
    """Train variant ``name`` for ``args.budget`` seconds and score it on ``test_rooms``."""
    overrides = {"epochs": 10**6, "time_limit_s": args.budget, "save_every": 0,
                 "batch_size": args.batch_size, "n_points": args.n_points, "device": "cpu",
                 "seed": args.seed, "columns_per_room": args.columns_per_room,
                 "lr_schedule": "cosine", "warmup_epochs": 1, **VARIANTS[name]}
    config = config_from_dict(TrainConfig, overrides)
    with tempfile.TemporaryDirectory() as out:
        tic = time.perf_counter()
        # validation on one held-out room keeps the per-epoch overhead small
        trainer = Trainer(config, out, train_rooms=train_rooms,
                          val_rooms=test_rooms[:1]).fit()
        trained = time.perf_counter() - tic
    tic = time.perf_counter()
    report = evaluate(trainer.model_, test_rooms, votes=1, n_points=args.n_points,
                      batch_size=args.batch_size, max_points=args.max_points)
    steps_per_epoch = (len(train_rooms) * (1 + (args.columns_per_room if "two_scale" in name
                                                else 0)) + args.batch_size - 1) // args.batch_size
    return {
        "variant": name, "epochs": len(trainer.history_),
        "steps": len(trainer.history_) * steps_per_epoch,
        "seg_oacc": report["seg"]["oacc"], "seg_miou": report["seg"]["miou"],
        "small_iou": {c: report["seg"]["iou"][c] for c in SMALL},
        "scene_oacc": report["scene"]["oacc"], "train_s": trained,
        "score_s": time.perf_counter() - tic,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budget", type=float, default=240.0,
                        help="training seconds per variant (default 240)")
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--train-per-scene", type=int, default=4)
    parser.add_argument("--test-per-scene", type=int, default=2)
    parser.add_argument("--room-points", type=int, default=60_000)
    parser.add_argument("--n-points", type=int, default=4096, help="points per sample")
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--columns-per-room", type=int, default=4)
    parser.add_argument("--max-points", type=int, default=None,
                        help="score at most this many anchors per room (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args(argv)

    tic = time.perf_counter()
    train_rooms = make_rooms(args.train_per_scene, 1, args.room_points, args.seed)
    # held-out rooms: indices after the training ones, so other layouts and scans
    test_rooms = make_rooms(args.test_per_scene, args.train_per_scene + 1, args.room_points,
                            args.seed)
    print(f"# {len(train_rooms)} training rooms, {len(test_rooms)} held-out rooms of "
          f"{args.room_points} points (generated in {time.perf_counter() - tic:.1f} s); "
          f"budget {args.budget:.0f} s per variant, B={args.batch_size}, N={args.n_points}; "
          f"torch threads {torch.get_num_threads()}, load {os.getloadavg()[0]:.1f}")
    results = []
    header = (f"{'variant':<28} {'epochs':>6} {'steps':>6} {'seg oAcc':>8} {'seg mIoU':>8} "
              f"{'scene oAcc':>10} {'train s':>8} {'score s':>8} {'RSS MB':>7}  small-class IoU")
    print(header)
    for name in args.variants:
        r = run_variant(name, train_rooms, test_rooms, args)
        results.append(r)
        small = " ".join(f"{c}={'-' if v is None else f'{v:.2f}'}"
                         for c, v in r["small_iou"].items())
        print(f"{name:<28} {r['epochs']:>6} {r['steps']:>6} {r['seg_oacc']:>8.3f} "
              f"{r['seg_miou']:>8.3f} {r['scene_oacc']:>10.3f} {r['train_s']:>8.1f} "
              f"{r['score_s']:>8.1f} {r['peak_rss_mb']:>7.0f}  {small}", flush=True)
    if args.json:
        from hybrid.fileio import write_json

        write_json(args.json, {"settings": vars(args), "results": results})


if __name__ == "__main__":
    main()
