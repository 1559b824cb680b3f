"""`hybrid train`: train the dual-task PointNet++ (or a baseline) on rooms in the S3DIS
layout ([Dual-task] §3-4; :mod:`hybrid.engine.trainer`).

Multi-GPU / multi-node: launch the same command through ``torchrun``, e.g.
``torchrun --nproc_per_node=4 -m hybrid.cli.main train --data D --out R``.
"""

from __future__ import annotations

import argparse
import logging
import os

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train", help="train the dual-task model (or a baseline) on a labelled data set",
        description="Train on the train split of DATA (S3DIS layout with splits.json, e.g. "
        "the synthetic benchmark of `hybrid synth`), validating every epoch on the val split. "
        "Defaults are the paper's setup (4096 points per sample, batch 24, Adam lr 1e-3, "
        "weight decay 1e-4, 50 epochs, single-task-optimum storage). RUN_DIR receives "
        "config.yaml, metrics.csv/.json, best.pt, last.pt and epoch_XXXX.pt. Options are set "
        "in a YAML/JSON file (--config) and/or as --set key=value overrides (repeatable), e.g. "
        "--set epochs=10 --set n_points=2048 --set storage=full_task --set model.tasks=[seg] "
        "--set augment.scale_low=0.9 --set seg_weights=balanced_cbrt; every key below is set "
        "the same way. Sampling: sampling=room (default, the paper's: every "
        "sample from the whole room) or sampling=two_scale (segmentation on vertical columns "
        "of column_size=2.0 metres, columns_per_room=4 per room and epoch, the scene on "
        "whole-room samples; column_balance=balanced_cbrt draws columns around rare classes "
        "more often; room_seg_loss=true also trains segmentation on whole rooms). Inputs: "
        "features=[rgb,room_xyz,normals,height] (normals: covariance normals facing the room "
        "centre; height: metres above the floor), frame=oriented (room_xyz from the oriented "
        "box: the same whatever the room's yaw). Augmentation for real scans: "
        "augment.color_dropout=0.2 augment.brightness=0.1 augment.contrast=0.2 "
        "augment.white_balance=0.1 (augment.rotate_z is on by default). Schedules: "
        "lr_schedule=step (lr_step, lr_gamma) or lr_schedule=cosine (lr_min), with "
        "warmup_epochs=1. init_weights=CHECKPOINT fine-tunes another run's weights "
        "(e.g. hybrid/assets/demo_model.pt; its input features must match); "
        "matmul_precision=medium multiplies in bfloat16 "
        "(about 1.25x faster steps on CPUs with AMX). Under torchrun it trains with "
        "DistributedDataParallel (nccl on GPUs, gloo on CPUs); docs/training.md has more.",
    )
    parser.add_argument("--data", metavar="DIR",
                        help="data folder: S3DIS layout, ScanNet scans, Matterport3D regions or "
                        "a PLY folder, with splits.json (ScanNet: or scannetv2_<split>.txt); "
                        "docs/datasets.md; sets data_root (optional with --resume)")
    parser.add_argument("--out", required=True, metavar="RUN_DIR", help="run folder")
    parser.add_argument("--config", metavar="FILE", help="YAML/JSON config file")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="override any TrainConfig value, nested with dots, e.g. --set "
                        "epochs=10 --set augment.scale_low=0.9 (repeatable)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in RUN_DIR from last.pt (its config.yaml is the "
                        "base config; overrides such as --set epochs=80 apply on top)")
    parser.add_argument("--overwrite", action="store_true",
                        help="start again even if RUN_DIR already holds a run")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from hybrid.config import load_config
    from hybrid.engine.config import TrainConfig
    from hybrid.engine.trainer import train
    from hybrid.errors import InputError
    from hybrid.fileio import check_output_dir

    out = check_output_dir(args.out)  # refused before the data load and the first epoch
    if args.resume and not (out / "last.pt").is_file():
        raise InputError(f"cannot resume: {out / 'last.pt'} does not exist; train without "
                         "--resume")
    base = args.config
    if base is None and args.resume and (out / "config.yaml").is_file():
        base = out / "config.yaml"
    overrides = list(args.set)
    if args.data is not None:
        overrides.append(f"data_root={args.data}")
    config = load_config(TrainConfig, base, overrides)
    if not config.data_root:
        raise InputError("no data: pass --data DIR (a folder in the S3DIS layout with "
                         "splits.json, e.g. made by `hybrid synth`)")
    trainer = train(config, out, resume=args.resume, overwrite=args.overwrite)
    if os.environ.get("RANK", "0") == "0":
        best = ", ".join(f"{task} mIoU {value:.4f}" for task, value in trainer.best_.items()
                         if value > 0)
        print(f"trained {len(trainer.history_)} epochs into {out}; best validation "
              f"{best or 'mIoU 0'}; best checkpoint: {trainer.best_path_ or 'none saved'}")
    return 0
