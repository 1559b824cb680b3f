#!/usr/bin/env bash
# Train the bundled demo model: the dual-task PointNet++ on the synthetic benchmark.
#
#   bash scripts/train_demo_model.sh            # the real run (30-40 min on 2 CPU cores)
#   DEMO_EPOCHS=1 DEMO_ROOMS=1 DEMO_POINTS=3000 DEMO_N_POINTS=256 DEMO_BATCH=4 \
#     DEMO_OUT=/tmp/demo DEMO_ASSETS=/tmp/demo/assets bash scripts/train_demo_model.sh
#                                               # a smoke test of the whole chain
#
# Steps: generate the benchmark (hybrid synth), train (hybrid train; train/val splits of
# the generator), score the best checkpoint on every point of the test rooms (hybrid
# evaluate, 3 votes), then copy best.pt to $DEMO_ASSETS/demo_model.pt (<= 20 MB) and write
# $DEMO_ASSETS/demo_model.json: test metrics, the exact commands, seed, wall times, config.
#
# Why these defaults (the paper trains 4096 points x batch 24 x 50 epochs on a GPU): on a
# 2-core CPU one dual-task step costs seconds, so the demo keeps whole-scene sampling but
# halves the sample (2048 points), uses batch 8, 2 samples per room per epoch and 20 rooms
# per scene of 20k points (72 training rooms, 18 steps per epoch), and 30 epochs with the
# learning rate halved every 10 (lr_step=10, lr_gamma=0.5) instead of 50 at a constant
# rate. At 2-3 s per 8 x 2048 step on two free cores that is 25-35 min of training plus
# about 3 min to generate and evaluate; scale DEMO_EPOCHS to the machine (the time per
# epoch is in $DEMO_OUT/run/metrics.csv). The paper's storage strategy (single-task
# optimum) picks best.pt. Every knob is an environment variable; DEMO_EXTRA adds
# `hybrid train` key=value options (e.g. DEMO_EXTRA="storage=full-task").
set -euo pipefail
cd "$(dirname "$0")/.."

ROOMS=${DEMO_ROOMS:-20}
POINTS=${DEMO_POINTS:-20000}
EPOCHS=${DEMO_EPOCHS:-30}
N_POINTS=${DEMO_N_POINTS:-2048}
BATCH=${DEMO_BATCH:-8}
SAMPLES=${DEMO_SAMPLES_PER_ROOM:-2}
SEED=${DEMO_SEED:-0}
LR_STEP=${DEMO_LR_STEP:-10}
VOTES=${DEMO_VOTES:-3}
EXTRA=${DEMO_EXTRA:-}
OUT=${DEMO_OUT:-out/demo_model}
ASSETS=${DEMO_ASSETS:-hybrid/assets}
if [ -x .venv/bin/hybrid ]; then BIN=.venv/bin/; else BIN=""; fi

DATA="$OUT/data"
RUN="$OUT/run"
mkdir -p "$OUT" "$ASSETS"

SYNTH_CMD=("${BIN}hybrid" --quiet synth --out "$DATA" --rooms "$ROOMS" --points "$POINTS"
           --seed "$SEED" --overwrite)
# shellcheck disable=SC2206  # DEMO_EXTRA is split into words on purpose
TRAIN_CMD=("${BIN}hybrid" train --data "$DATA" --out "$RUN" --overwrite
           "model=dual_task_pointnet2" "epochs=$EPOCHS" "n_points=$N_POINTS"
           "batch_size=$BATCH" "samples_per_room=$SAMPLES" "seed=$SEED" "device=auto"
           "lr_step=$LR_STEP" "lr_gamma=0.5"
           "cache_dir=$OUT/cache" $EXTRA)
EVAL_CMD=("${BIN}hybrid" evaluate --checkpoint "$RUN/best.pt" --data "$DATA" --split test
          --votes "$VOTES" --seed "$SEED" --cache-dir "$OUT/cache"
          --out "$RUN/test_report.json")

t0=$(date +%s)
echo "== 1/4 synthetic benchmark: $ROOMS rooms per scene, $POINTS points each"
"${SYNTH_CMD[@]}"
t1=$(date +%s)
echo "== 2/4 training ($EPOCHS epochs, $N_POINTS points, batch $BATCH)"
"${TRAIN_CMD[@]}"
t2=$(date +%s)
echo "== 3/4 evaluation on the test split ($VOTES votes)"
"${EVAL_CMD[@]}"
t3=$(date +%s)
echo "== 4/4 packaging into $ASSETS"

export DEMO_RUN="$RUN" DEMO_ASSETS_DIR="$ASSETS" DEMO_SEED_USED="$SEED"
export DEMO_SECONDS="$((t1 - t0)) $((t2 - t1)) $((t3 - t2))"
export DEMO_CMDS
DEMO_CMDS=$(printf '%q ' "${SYNTH_CMD[@]}"; printf '\n'; printf '%q ' "${TRAIN_CMD[@]}"
            printf '\n'; printf '%q ' "${EVAL_CMD[@]}")
"${BIN}python" - <<'EOF'
import json, os, platform, shutil
from pathlib import Path

import torch

import hybrid
from hybrid.engine.checkpoint import load_checkpoint
from hybrid.fileio import write_atomic, write_json

run, assets = Path(os.environ["DEMO_RUN"]), Path(os.environ["DEMO_ASSETS_DIR"])
best = run / "best.pt"
size = best.stat().st_size
if size > 20 * 2**20:
    raise SystemExit(f"{best} is {size / 2**20:.1f} MB, over the 20 MB package-data limit")
ckpt = load_checkpoint(best)  # refuses a damaged file before it is shipped
report = json.loads((run / "test_report.json").read_text())
synth, train, evaluate = (int(s) for s in os.environ["DEMO_SECONDS"].split())
target = assets / "demo_model.pt"
write_atomic(target, lambda p: shutil.copyfile(best, p))
scores = {task: {k: report[task][k] for k in ("oacc", "macc", "miou")}
          for task in ("seg", "scene") if task in report}
write_json(assets / "demo_model.json", {
    "model": ckpt.model_config,
    "test": {**scores, "seg_iou": report.get("seg", {}).get("iou"),
             "rooms": len(report["rooms"]), "points": report["points"],
             "votes": report["settings"]["votes"]},
    "targets": {"seg_miou": 0.70, "scene_oacc": 0.80,
                "met": bool(scores.get("seg", {}).get("miou", 0) >= 0.70
                            and scores.get("scene", {}).get("oacc", 0) >= 0.80)},
    "validation_best": ckpt.extra.get("best"),
    "best_epoch": ckpt.epoch,
    "seed": int(os.environ["DEMO_SEED_USED"]),
    "commands": os.environ["DEMO_CMDS"].splitlines(),
    "wall_time_s": {"synth": synth, "train": train, "evaluate": evaluate,
                    "total": synth + train + evaluate},
    "train_config": ckpt.train_config,
    "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                "torch": torch.__version__, "hybrid": hybrid.__version__,
                "device": "cuda" if torch.cuda.is_available() else "cpu"},
    "size_bytes": size,
})
print(f"demo model: {target} ({size / 2**20:.1f} MB); test seg oAcc "
      f"{scores.get('seg', {}).get('oacc')}, mIoU {scores.get('seg', {}).get('miou')}; "
      f"scene oAcc {scores.get('scene', {}).get('oacc')}")
EOF
