"""Robustness of a trained dual-task model to the synthetic generator's knobs.

Scores a checkpoint (default: the bundled model ``hybrid/assets/demo_model.pt``, loaded
with :func:`hybrid.engine.checkpoint.load_model`) on small sets of synthetic rooms made
with one knob changed at a time from the base set (the knobs the model was trained
with: 100 000 points, 1-3 scanners, noise 5 mm, axis-aligned): range noise 0.02 m, 1 and
6 scanners, 50k and 1M points, rooms turned by a random yaw, hand-held RGB-D capture,
and another seed. Prints per set the point mIoU and the scene accuracy, and their drop
from the base set; writes every set's room parameters and scores to
``<out>/robustness.json`` (``<out>/robustness_config.json``: the knobs of every set).

``--train`` first trains a small model on the base knobs (``--train-rooms`` rooms per
scene, ``--epochs`` epochs) and scores that instead.

    python benchmarks/bench_robustness.py                        # bundled model, 1 room/scene/set
    python benchmarks/bench_robustness.py --rooms 3 --votes 3
    python benchmarks/bench_robustness.py --train --epochs 3 --sets base rgbd rotated
"""

from __future__ import annotations

import hybrid.cli  # noqa: F401  (OMP_WAIT_POLICY=PASSIVE before torch loads, as `hybrid` does)

# isort: split
import argparse
import os
import time
from dataclasses import asdict
from pathlib import Path

from hybrid.data.synthetic import check_room_params, generate_room, room_seed
from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.fileio import write_json

#: Base set: the knobs of the bundled model's last training stages (``hybrid synth
#: --points 100000``).
BASE = {"points": 100_000}
#: One knob changed per set (seed: the data-set seed offset of the "another seed" set).
SETS: dict[str, dict] = {
    "base": {}, "noise 0.02": {"noise": 0.02}, "1 scanner": {"scanners": 1},
    "6 scanners": {"scanners": 6}, "50k points": {"points": 50_000},
    "1M points": {"points": 1_000_000}, "rotated": {"yaw": "random"},
    "rgbd": {"capture": "rgbd"}, "another seed": {"seed": 1},
}


def _rooms(knobs: dict, rooms: int, seed: int) -> tuple:
    """The room parameters of a set and its rooms (``rooms`` per scene)."""
    knobs = dict(knobs)
    seed += knobs.pop("seed", 0)
    params = check_room_params(**{**BASE, **knobs})
    return params, [generate_room(s, room_seed(seed, s, k), index=k, **asdict(params))
                    for s in range(len(DEFAULT_TAXONOMY.scenes)) for k in range(1, rooms + 1)]


def _train(out: Path, rooms: int, epochs: int, seed: int) -> Path:
    """A small model trained on ``rooms`` base rooms per scene (data seed 0)."""
    from hybrid.data.synthetic import write_benchmark
    from hybrid.engine.config import TrainConfig
    from hybrid.engine.trainer import train

    data = write_benchmark(out / "data", rooms, seed=0, overwrite=True, **BASE)
    config = TrainConfig(data_root=str(data), epochs=epochs, batch_size=8, n_points=4096,
                         seed=seed, lr_step=max(1, epochs // 2), lr_gamma=0.5,
                         cache_dir=str(out / "cache"))
    train(config, out / "run", overwrite=True)
    return out / "run" / "best.pt"


def main() -> None:
    from hybrid.engine.checkpoint import load_checkpoint, model_from_checkpoint
    from hybrid.engine.evaluate import evaluate
    from hybrid.infer import demo_model_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="model to score (default: the bundled demo model)")
    parser.add_argument("--train", action="store_true", help="train a small model first")
    parser.add_argument("--train-rooms", type=int, default=5, help="rooms per scene (--train)")
    parser.add_argument("--epochs", type=int, default=3, help="epochs (--train)")
    parser.add_argument("--rooms", type=int, default=1, help="rooms per scene per set (1)")
    parser.add_argument("--seed", type=int, default=100,
                        help="data-set seed of the scored rooms (training used 0)")
    parser.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS),
                        metavar="SET", help=f"sets to score (default: all of {list(SETS)})")
    parser.add_argument("--votes", type=int, default=1, help="inference votes (1)")
    parser.add_argument("--max-points", type=int, default=100_000,
                        help="predict at most this many points per room and interpolate "
                        "the rest (default 100000; 0: every point)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path, default=Path("out/bench_robustness"))
    args = parser.parse_args()

    args.out.mkdir(parents=True, exist_ok=True)
    checkpoint = args.checkpoint or demo_model_path()
    if args.train:
        checkpoint = _train(args.out, args.train_rooms, args.epochs, seed=0)
    ckpt = load_checkpoint(checkpoint)
    model = model_from_checkpoint(ckpt, device=args.device)
    n_points = (ckpt.train_config or {}).get("n_points", 4096)
    sets = ["base", *[s for s in args.sets if s != "base"]]
    print(f"checkpoint {checkpoint}; {args.rooms} room(s) per scene per set, seed "
          f"{args.seed}, votes {args.votes}, max points {args.max_points or 'all'}; "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'set':<13} {'points':>11} {'gen s':>7} {'eval s':>7} {'mIoU':>6} {'dmIoU':>7} "
          f"{'scene acc':>9} {'dacc':>7}")
    results, config = {}, {"checkpoint": str(checkpoint), "base": BASE, "seed": args.seed,
                           "rooms_per_scene": args.rooms, "votes": args.votes,
                           "max_points": args.max_points, "sets": {}}
    for name in sets:
        started = time.perf_counter()
        params, rooms = _rooms(SETS[name], args.rooms, args.seed)
        generated = time.perf_counter() - started
        config["sets"][name] = {**asdict(params), "seed": args.seed + SETS[name].get("seed", 0)}
        started = time.perf_counter()
        report = evaluate(model, rooms, votes=args.votes, n_points=n_points,
                          device=args.device, max_points=args.max_points or None)
        miou, acc = report["seg"]["miou"], report["scene"]["oacc"]
        results[name] = {"miou": miou, "scene_acc": acc, "points": report["points"],
                         "iou": report["seg"]["iou"], "generate_s": generated,
                         "evaluate_s": time.perf_counter() - started}
        base = results["base"]
        print(f"{name:<13} {report['points']:>11,} {generated:>7.1f} "
              f"{results[name]['evaluate_s']:>7.1f} {miou:>6.3f} {miou - base['miou']:>+7.3f} "
              f"{acc:>9.3f} {acc - base['scene_acc']:>+7.3f}", flush=True)
        write_json(args.out / "robustness_config.json", config)
        write_json(args.out / "robustness.json", {"config": config, "results": results})


if __name__ == "__main__":
    main()
