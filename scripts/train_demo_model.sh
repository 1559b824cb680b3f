#!/usr/bin/env bash
# Train the bundled demo model: the dual-task PointNet++ on the synthetic benchmark.
#
#   bash scripts/train_demo_model.sh            # the real run (about 5 h on 2 CPU cores)
#   DEMO_INIT=model.pt DEMO_INIT_INFO=model.json bash scripts/train_demo_model.sh
#                                               # stages 2c-2e only, from an earlier model
#   DEMO_INIT=model.pt DEMO_INIT_INFO=model.json DEMO_INIT_AFTER=2d bash scripts/train_demo_model.sh
#                                               # stages 2e-2f only, from a model of stage 2d
#   DEMO_INIT=model.pt DEMO_INIT_INFO=model.json DEMO_INIT_AFTER=2e bash scripts/train_demo_model.sh
#                                               # stages 2f-2g only, from a model of stage 2e
#   DEMO_INIT=model.pt DEMO_INIT_INFO=model.json DEMO_INIT_AFTER=2f bash scripts/train_demo_model.sh
#                                               # stages 2g-2h only, from a model of stage 2f
#   DEMO_INIT=model.pt DEMO_INIT_INFO=model.json DEMO_INIT_AFTER=2g bash scripts/train_demo_model.sh
#                                               # stage 2h only, from a model of stage 2g
#   DEMO_EPOCHS=1 DEMO_FT_EPOCHS=1 DEMO_FULL_EPOCHS=1 DEMO_COSINE_EPOCHS=1 DEMO_MIX_EPOCHS=1 \
#     DEMO_MIX2_EPOCHS=1 DEMO_MIX3_EPOCHS=1 DEMO_MIX4_EPOCHS=1 \
#     DEMO_ROOMS=5 \
#     DEMO_POINTS=3000 DEMO_FULL_POINTS=6000 DEMO_N_POINTS=256 DEMO_BATCH=4 \
#     DEMO_OUT=/tmp/demo DEMO_ASSETS=/tmp/demo/assets bash scripts/train_demo_model.sh
#                                               # a smoke test of the whole chain
#
# Steps: generate the benchmark (hybrid synth), train in eight stages (hybrid train; train/val
# splits of the generator), score the best checkpoint on every point of the test rooms (hybrid
# evaluate, 3 votes), then copy best.pt to $DEMO_ASSETS/demo_model.pt (<= 20 MB) and write
# $DEMO_ASSETS/demo_model.json: test metrics, the exact commands, seed, wall times, config.
#
# Why these defaults (the paper trains 4096 points x batch 24 x 50 epochs on a GPU): on a
# 2-core CPU one dual-task step of 8 x 4096 points costs 3.5-5 s, so the demo keeps the
# paper's whole-scene samples of 4096 points but uses batch 8 and 50 rooms per scene of
# 20k points (180 training rooms). Stage 2a: 19 epochs, one sample per room (23 steps
# per epoch), the learning rate halved every 8 epochs. Stage 2b fine-tunes its weights
# (init_weights) with two samples per room per epoch, lr 5e-4 halved every 12 epochs
# and cube-root class weights (balanced_cbrt), which lift the small classes (tables,
# pillows, boards) that plain cross-entropy leaves at IoU 0; DEMO_FT_EPOCHS=0 skips it.
# Stages 2c and 2d fine-tune 2b's best.pt (or DEMO_INIT) on the fuller rooms of the current
# generator at DEMO_FULL_POINTS points per room, whole-room samples (two per room and epoch;
# whole rooms beat 2 m columns at this budget, docs/training.md), cube-root class weights:
# 2c at a constant lr 5e-4 for DEMO_FULL_EPOCHS, 2d from 2c's last.pt down a cosine from
# 5e-4 to 1e-5 over DEMO_COSINE_EPOCHS with bfloat16 products (matmul_precision=medium,
# faster on CPUs with AMX). Stage 2e fine-tunes 2d's best.pt on a mixed set: the scanner
# rooms of 2c-2d (Area_1) beside as many hand-held RGB-D captures of other rooms turned by a
# random yaw (Area_2, generator seed + 1), in the oriented frame (frame=oriented: room_xyz
# along the footprint's own axes, so a turned scan looks like an axis-aligned one), lr 3e-4
# down a cosine to 1e-5 over DEMO_MIX_EPOCHS. Stage 2f restarts that cosine from 2e's
# best.pt on the same mixed set for DEMO_MIX2_EPOCHS (a warm restart: the bundled model's
# 2e had seen generator-version-3 rooms, its 2f the fuller version-4 ones). Stage 2g restarts
# once more from 2f's best.pt, at a lower peak (DEMO_MIX3_LR, 1.5e-4) for DEMO_MIX3_EPOCHS: 2f's
# restart at 3e-4 had first lost 0.04 validation mIoU and was still climbing when its cosine
# ended; DEMO_MIX3_EPOCHS=0 ends the chain at 2f. Stage 2h is a third warm restart from 2g's
# best.pt on the same rooms, at a lower peak again (DEMO_MIX4_LR, 1e-4) for DEMO_MIX4_EPOCHS:
# 2g's validation mIoU was still rising at its last epoch, and another pass over the same
# rooms had beaten twice the rooms (docs/training.md); DEMO_MIX4_EPOCHS=0 ends the chain at
# 2g. DEMO_INIT_INFO
# (the JSON that came with DEMO_INIT) is kept in demo_model.json as the history of the
# earlier stages; DEMO_INIT_AFTER=2d, 2e, 2f or 2g says DEMO_INIT is a model of that stage and
# runs only the stages after it.
# The paper's storage strategy (single-task optimum) picks best.pt of the last stage.
# Every knob is an environment variable; DEMO_EXTRA / DEMO_FT_EXTRA add `hybrid train`
# options to a stage (e.g. "--set storage=full_task"); DEMO_REUSE=1 keeps stages
# already done (packages existing runs).
set -euo pipefail
cd "$(dirname "$0")/.."

ROOMS=${DEMO_ROOMS:-50}
POINTS=${DEMO_POINTS:-20000}
EPOCHS=${DEMO_EPOCHS:-19}
N_POINTS=${DEMO_N_POINTS:-4096}
BATCH=${DEMO_BATCH:-8}
SAMPLES=${DEMO_SAMPLES_PER_ROOM:-1}
SEED=${DEMO_SEED:-0}
LR_STEP=${DEMO_LR_STEP:-8}
VOTES=${DEMO_VOTES:-3}
EXTRA=${DEMO_EXTRA:-}
FT_EPOCHS=${DEMO_FT_EPOCHS:-30}
FT_EXTRA=${DEMO_FT_EXTRA:-}
FULL_POINTS=${DEMO_FULL_POINTS:-100000}
FULL_EPOCHS=${DEMO_FULL_EPOCHS:-11}
COSINE_EPOCHS=${DEMO_COSINE_EPOCHS:-30}
MIX_EPOCHS=${DEMO_MIX_EPOCHS:-12}
MIX2_EPOCHS=${DEMO_MIX2_EPOCHS:-12}
MIX3_EPOCHS=${DEMO_MIX3_EPOCHS:-10}
MIX3_LR=${DEMO_MIX3_LR:-1.5e-4}
MIX4_EPOCHS=${DEMO_MIX4_EPOCHS:-10}
MIX4_LR=${DEMO_MIX4_LR:-1e-4}
FULL_EXTRA=${DEMO_FULL_EXTRA:-}
INIT=${DEMO_INIT:-}
INIT_INFO=${DEMO_INIT_INFO:-}
INIT_AFTER=${DEMO_INIT_AFTER:-2b}
case "$INIT_AFTER" in 2b|2d|2e|2f|2g) ;; *) echo "DEMO_INIT_AFTER must be 2b, 2d, 2e, 2f or 2g" >&2; exit 2;; esac
if [ -z "$INIT" ]; then INIT_AFTER=""; fi
if [ "$INIT_AFTER" = 2f ] && [ "$MIX3_EPOCHS" -le 0 ]; then
    echo "DEMO_INIT_AFTER=2f trains stages 2g-2h: DEMO_MIX3_EPOCHS must be positive" >&2; exit 2
fi
if [ "$INIT_AFTER" = 2g ] && [ "$MIX4_EPOCHS" -le 0 ]; then
    echo "DEMO_INIT_AFTER=2g trains stage 2h only: DEMO_MIX4_EPOCHS must be positive" >&2; exit 2
fi
# true when this run trains stage $1: every stage without DEMO_INIT, else those after its stage
trains() { [ -z "$INIT_AFTER" ] || [[ "$1" > "$INIT_AFTER" ]]; }
OUT=${DEMO_OUT:-out/demo_model}
ASSETS=${DEMO_ASSETS:-hybrid/assets}
if [ -x .venv/bin/hybrid ]; then BIN=.venv/bin/; else BIN=""; fi

DATA="$OUT/data"
FULL_DATA="$OUT/data_full"
RGBD_DATA="$OUT/data_rgbd"
MIXED_DATA="$OUT/data_mixed"
BASE_RUN="$OUT/run"
FT_RUN="$OUT/finetune"
FULL_RUN="$OUT/full"
COSINE_RUN="$OUT/full_cosine"
MIX_RUN="$OUT/mixed"
MIX2_RUN="$OUT/mixed2"
MIX3_RUN="$OUT/mixed3"
MIX4_RUN="$OUT/mixed4"
if [ "$INIT_AFTER" = 2g ]; then MIX3_EPOCHS=0; fi  # stage 2g is DEMO_INIT itself
# the run whose best.pt ships: the last stage trained
if [ "$MIX4_EPOCHS" -gt 0 ]; then RUN="$MIX4_RUN"
elif [ "$MIX3_EPOCHS" -gt 0 ]; then RUN="$MIX3_RUN"; else RUN="$MIX2_RUN"; fi
if [ "$INIT_AFTER" = 2d ]; then MIX_START="$INIT"; else MIX_START="$COSINE_RUN/best.pt"; fi
if [ "$INIT_AFTER" = 2e ]; then MIX2_START="$INIT"; else MIX2_START="$MIX_RUN/best.pt"; fi
if [ "$INIT_AFTER" = 2f ]; then MIX3_START="$INIT"; else MIX3_START="$MIX2_RUN/best.pt"; fi
if [ "$INIT_AFTER" = 2g ]; then MIX4_START="$INIT"; else MIX4_START="$MIX3_RUN/best.pt"; fi
if [ -n "$INIT" ]; then START="$INIT"
elif [ "$FT_EPOCHS" -gt 0 ]; then START="$FT_RUN/best.pt"
else START="$BASE_RUN/best.pt"; fi
mkdir -p "$OUT" "$ASSETS"

SYNTH_CMD=("${BIN}hybrid" --quiet synth --out "$DATA" --rooms "$ROOMS" --points "$POINTS"
           --seed "$SEED" --overwrite)
FULL_SYNTH_CMD=("${BIN}hybrid" --quiet synth --out "$FULL_DATA" --rooms "$ROOMS"
                --points "$FULL_POINTS" --seed "$SEED" --overwrite)
RGBD_SYNTH_CMD=("${BIN}hybrid" --quiet synth --out "$RGBD_DATA" --rooms "$ROOMS"
                --points "$FULL_POINTS" --seed "$((SEED + 1))" --capture rgbd --yaw random
                --overwrite)
# shellcheck disable=SC2206  # DEMO_EXTRA is split into words on purpose
TRAIN_CMD=("${BIN}hybrid" train --data "$DATA" --out "$BASE_RUN" --overwrite
           --set "model=dual_task_pointnet2" --set "epochs=$EPOCHS"
           --set "n_points=$N_POINTS" --set "batch_size=$BATCH"
           --set "samples_per_room=$SAMPLES" --set "seed=$SEED" --set "device=auto"
           --set "lr_step=$LR_STEP" --set "lr_gamma=0.5" --set "cache_dir=$OUT/cache" $EXTRA)
# shellcheck disable=SC2206
FT_CMD=("${BIN}hybrid" train --data "$DATA" --out "$FT_RUN" --overwrite
        --set "model=dual_task_pointnet2" --set "init_weights=$BASE_RUN/last.pt"
        --set "epochs=$FT_EPOCHS" --set "n_points=$N_POINTS" --set "batch_size=$BATCH"
        --set "samples_per_room=2" --set "seed=$SEED" --set "device=auto" --set "lr=5e-4"
        --set "lr_step=12" --set "lr_gamma=0.5" --set "seg_weights=balanced_cbrt"
        --set "cache_dir=$OUT/cache" $FT_EXTRA)
# options of both full-resolution stages
FULL_COMMON=(--set "model=dual_task_pointnet2" --set "n_points=$N_POINTS"
             --set "batch_size=$BATCH" --set "samples_per_room=2" --set "seed=$SEED"
             --set "device=auto" --set "lr=5e-4" --set "seg_weights=balanced_cbrt"
             --set "cache_dir=$OUT/cache_full")
# shellcheck disable=SC2206
FULL_CMD=("${BIN}hybrid" train --data "$FULL_DATA" --out "$FULL_RUN" --overwrite
          "${FULL_COMMON[@]}" --set "init_weights=$START" --set "epochs=$FULL_EPOCHS" $FULL_EXTRA)
# shellcheck disable=SC2206
COSINE_CMD=("${BIN}hybrid" train --data "$FULL_DATA" --out "$COSINE_RUN" --overwrite
            "${FULL_COMMON[@]}" --set "init_weights=$FULL_RUN/last.pt"
            --set "epochs=$COSINE_EPOCHS" --set "lr_schedule=cosine" --set "lr_min=1e-5"
            --set "matmul_precision=medium" $FULL_EXTRA)
# options of the mixed-set stages (2e, and 2f and 2g its warm restarts)
MIX_COMMON=("${FULL_COMMON[@]}" --set "cache_dir=$OUT/cache_mixed" --set "frame=oriented"
            --set "lr=3e-4" --set "lr_schedule=cosine" --set "lr_min=1e-5"
            --set "matmul_precision=medium")
# shellcheck disable=SC2206
MIX_CMD=("${BIN}hybrid" train --data "$MIXED_DATA" --out "$MIX_RUN" --overwrite
         "${MIX_COMMON[@]}" --set "init_weights=$MIX_START" --set "epochs=$MIX_EPOCHS"
         $FULL_EXTRA)
# shellcheck disable=SC2206
MIX2_CMD=("${BIN}hybrid" train --data "$MIXED_DATA" --out "$MIX2_RUN" --overwrite
          "${MIX_COMMON[@]}" --set "init_weights=$MIX2_START" --set "epochs=$MIX2_EPOCHS"
          $FULL_EXTRA)
# shellcheck disable=SC2206
MIX3_CMD=("${BIN}hybrid" train --data "$MIXED_DATA" --out "$MIX3_RUN" --overwrite
          "${MIX_COMMON[@]}" --set "init_weights=$MIX3_START" --set "epochs=$MIX3_EPOCHS"
          --set "lr=$MIX3_LR" $FULL_EXTRA)
# shellcheck disable=SC2206
MIX4_CMD=("${BIN}hybrid" train --data "$MIXED_DATA" --out "$MIX4_RUN" --overwrite
          "${MIX_COMMON[@]}" --set "init_weights=$MIX4_START" --set "epochs=$MIX4_EPOCHS"
          --set "lr=$MIX4_LR" $FULL_EXTRA)
# the headline scores stay those of the scanner test rooms; the RGB-D ones go beside them
EVAL_CMD=("${BIN}hybrid" evaluate --checkpoint "$RUN/best.pt" --data "$FULL_DATA"
          --split test --votes "$VOTES" --seed "$SEED" --cache-dir "$OUT/cache_full"
          --out "$RUN/test_report.json")
RGBD_EVAL_CMD=("${BIN}hybrid" evaluate --checkpoint "$RUN/best.pt" --data "$RGBD_DATA"
               --split test --votes "$VOTES" --seed "$SEED" --cache-dir "$OUT/cache_mixed"
               --out "$RUN/test_rgbd_report.json")

# A mixed set: the given data sets' rooms as areas 1, 2, ... of one S3DIS-layout folder
# (links), with the union of their splits. mix_data OUT SET...
mix_data() {
    local out="$1"; shift
    rm -rf "$out" && mkdir -p "$out"
    local area=0 set
    for set in "$@"; do
        area=$((area + 1))
        ln -s "$(cd "$set" && pwd)/Area_1" "$out/Area_$area"
    done
    "${BIN}python" - "$out" "$@" <<'MIX'
import json, sys
from pathlib import Path

mixed, *sets = (Path(p) for p in sys.argv[1:])
splits, sources = {}, {}
for area, data in enumerate(sets, start=1):
    for split, rooms in json.loads((data / "splits.json").read_text()).items():
        splits.setdefault(split, []).extend(
            r.replace("Area_1/", f"Area_{area}/", 1) for r in rooms)
    sources[f"Area_{area}"] = json.loads((data / "synth_config.json").read_text())
(mixed / "splits.json").write_text(json.dumps(splits, indent=2) + "\n")
(mixed / "sources.json").write_text(json.dumps(sources, indent=2) + "\n")
MIX
}

# DEMO_REUSE=1 keeps stages already done (the data set, a stopped run's best.pt): the
# packaging then records the training time from metrics.csv and the epochs it reached
REUSE=${DEMO_REUSE:-}
t0=$(date +%s)
echo "== 1/4 synthetic benchmark: $ROOMS rooms per scene, $POINTS and $FULL_POINTS points each"
if [ -z "$INIT" ]; then
    if [ -n "$REUSE" ] && [ -f "$DATA/splits.json" ]; then echo "(reusing $DATA)"; else "${SYNTH_CMD[@]}"; fi
fi
if [ -n "$REUSE" ] && [ -f "$FULL_DATA/splits.json" ]; then echo "(reusing $FULL_DATA)"; else "${FULL_SYNTH_CMD[@]}"; fi
if [ -n "$REUSE" ] && [ -f "$RGBD_DATA/splits.json" ]; then echo "(reusing $RGBD_DATA)"; else "${RGBD_SYNTH_CMD[@]}"; fi
mix_data "$MIXED_DATA" "$FULL_DATA" "$RGBD_DATA"
t1=$(date +%s)
if [ -z "$INIT" ]; then
    echo "== 2/4 training ($EPOCHS epochs, $N_POINTS points, batch $BATCH; then $FT_EPOCHS fine-tuning)"
    if [ -n "$REUSE" ] && [ -f "$BASE_RUN/last.pt" ]; then echo "(reusing $BASE_RUN)"; else "${TRAIN_CMD[@]}"; fi
    if [ "$FT_EPOCHS" -gt 0 ]; then
        if [ -n "$REUSE" ] && [ -f "$FT_RUN/best.pt" ]; then echo "(reusing $FT_RUN)"; else "${FT_CMD[@]}"; fi
    fi
fi
if trains 2c; then
    echo "== 2c-2d/4 fine-tuning on $FULL_POINTS-point rooms ($FULL_EPOCHS + $COSINE_EPOCHS epochs) from $START"
    if [ -n "$REUSE" ] && [ -f "$FULL_RUN/last.pt" ]; then echo "(reusing $FULL_RUN)"; else "${FULL_CMD[@]}"; fi
    if [ -n "$REUSE" ] && [ -f "$COSINE_RUN/best.pt" ]; then echo "(reusing $COSINE_RUN)"; else "${COSINE_CMD[@]}"; fi
fi
if trains 2e; then
    echo "== 2e/4 fine-tuning on scanner + turned RGB-D rooms ($MIX_EPOCHS epochs) from $MIX_START"
    if [ -n "$REUSE" ] && [ -f "$MIX_RUN/best.pt" ]; then echo "(reusing $MIX_RUN)"; else "${MIX_CMD[@]}"; fi
fi
if trains 2f; then
    echo "== 2f/4 warm restart on the same rooms ($MIX2_EPOCHS epochs) from $MIX2_START"
    if [ -n "$REUSE" ] && [ -f "$MIX2_RUN/best.pt" ]; then echo "(reusing $MIX2_RUN)"; else "${MIX2_CMD[@]}"; fi
fi
if [ "$MIX3_EPOCHS" -gt 0 ]; then
    echo "== 2g/4 second warm restart, peak lr $MIX3_LR ($MIX3_EPOCHS epochs) from $MIX3_START"
    if [ -n "$REUSE" ] && [ -f "$MIX3_RUN/best.pt" ]; then echo "(reusing $MIX3_RUN)"; else "${MIX3_CMD[@]}"; fi
fi
if [ "$MIX4_EPOCHS" -gt 0 ]; then
    echo "== 2h/4 third warm restart, peak lr $MIX4_LR ($MIX4_EPOCHS epochs) from $MIX4_START"
    if [ -n "$REUSE" ] && [ -f "$MIX4_RUN/best.pt" ]; then echo "(reusing $MIX4_RUN)"; else "${MIX4_CMD[@]}"; fi
fi
t2=$(date +%s)
echo "== 3/4 evaluation on the test split, scanner and RGB-D rooms ($VOTES votes)"
"${EVAL_CMD[@]}"
"${RGBD_EVAL_CMD[@]}"
t3=$(date +%s)
echo "== 4/4 packaging into $ASSETS"

# the stages this run trained, as "name=run_dir" words
stages=""
if [ "$MIX4_EPOCHS" -gt 0 ]; then stages="2h=$MIX4_RUN"; fi
if [ "$MIX3_EPOCHS" -gt 0 ]; then stages="2g=$MIX3_RUN $stages"; fi
if trains 2f; then stages="2f=$MIX2_RUN $stages"; fi
if trains 2e; then stages="2e=$MIX_RUN $stages"; fi
if trains 2c; then
    stages="2c=$FULL_RUN 2d=$COSINE_RUN $stages"
fi
if [ -z "$INIT" ] && [ "$FT_EPOCHS" -gt 0 ]; then stages="2a=$BASE_RUN 2b=$FT_RUN $stages"
elif [ -z "$INIT" ]; then stages="2a=$BASE_RUN $stages"; fi
export DEMO_RUN="$RUN" DEMO_ASSETS_DIR="$ASSETS" DEMO_SEED_USED="$SEED"
export DEMO_INIT="$INIT" DEMO_INIT_INFO="$INIT_INFO" DEMO_STAGE_RUNS="$stages"
export DEMO_SECONDS="$((t1 - t0)) $((t3 - t2))"
export DEMO_CMDS
DEMO_CMDS=$(if [ -z "$INIT" ]; then printf '%q ' "${SYNTH_CMD[@]}"; printf '\n'; fi
            printf '%q ' "${FULL_SYNTH_CMD[@]}"; printf '\n'
            printf '%q ' "${RGBD_SYNTH_CMD[@]}"; printf '\n'
            if [ -z "$INIT" ]; then printf '%q ' "${TRAIN_CMD[@]}"; printf '\n'; fi
            if [ -z "$INIT" ] && [ "$FT_EPOCHS" -gt 0 ]; then printf '%q ' "${FT_CMD[@]}"; printf '\n'; fi
            if trains 2c; then
                printf '%q ' "${FULL_CMD[@]}"; printf '\n'; printf '%q ' "${COSINE_CMD[@]}"; printf '\n'
            fi
            if trains 2e; then
                printf '%q ' "${MIX_CMD[@]}"; printf '\n'
            fi
            if trains 2f; then printf '%q ' "${MIX2_CMD[@]}"; printf '\n'; fi
            if [ "$MIX3_EPOCHS" -gt 0 ]; then printf '%q ' "${MIX3_CMD[@]}"; printf '\n'; fi
            if [ "$MIX4_EPOCHS" -gt 0 ]; then printf '%q ' "${MIX4_CMD[@]}"; printf '\n'; fi
            printf '%q ' "${EVAL_CMD[@]}"; printf '\n'; printf '%q ' "${RGBD_EVAL_CMD[@]}")
"${BIN}python" - <<'EOF'
import hashlib, json, os, platform, shutil
from pathlib import Path

import torch

import hybrid
from hybrid.engine.checkpoint import load_checkpoint
from hybrid.fileio import write_atomic, write_json

run, assets = Path(os.environ["DEMO_RUN"]), Path(os.environ["DEMO_ASSETS_DIR"])


def curve(run_dir):
    return (run_dir / "metrics.csv").read_text().strip().splitlines()


def stage(name, run_dir):
    seconds = sum(float(row.split(",")[-1]) for row in curve(run_dir)[1:])
    return {"stage": name, "epochs_trained": len(curve(run_dir)) - 1,
            "train_s": round(seconds), "validation_curve": curve(run_dir)}


best = run / "best.pt"
size = best.stat().st_size
if size > 20 * 2**20:
    raise SystemExit(f"{best} is {size / 2**20:.1f} MB, over the 20 MB package-data limit")
ckpt = load_checkpoint(best)  # refuses a damaged file before it is shipped
report = json.loads((run / "test_report.json").read_text())
rgbd_report = json.loads((run / "test_rgbd_report.json").read_text())
synth, evaluate = (int(s) for s in os.environ["DEMO_SECONDS"].split())
stages = [stage(name, Path(run_dir)) for name, run_dir in
          (word.split("=", 1) for word in os.environ["DEMO_STAGE_RUNS"].split())]
train = sum(st["train_s"] for st in stages)  # the training seconds of the stages' metrics.csv
target = assets / "demo_model.pt"
write_atomic(target, lambda p: shutil.copyfile(best, p))


def test_scores(report):
    scores = {task: {k: report[task][k] for k in ("oacc", "macc", "miou")}
              for task in ("seg", "scene") if task in report}
    return {**scores, "seg_iou": report.get("seg", {}).get("iou"),
            "rooms": len(report["rooms"]), "points": report["points"],
            "votes": report["settings"]["votes"]}


scores = test_scores(report)
write_json(assets / "demo_model.json", {
    "model": ckpt.model_config,
    "test": scores,
    "test_rgbd": test_scores(rgbd_report),
    "targets": {"seg_miou": 0.70, "class_iou_min": 0.35, "scene_oacc": 0.95,
                "met": bool(scores.get("seg", {}).get("miou", 0) >= 0.70
                            and min([v for v in report.get("seg", {}).get("iou", {}).values()
                                    if v is not None] or [0]) >= 0.35
                            and scores.get("scene", {}).get("oacc", 0) >= 0.95)},
    "validation_best": ckpt.extra.get("best"),
    "best_epoch": ckpt.epoch,
    "epochs_trained": len(curve(run)) - 1,
    "stages": stages,
    **({"init": {"checkpoint": os.environ["DEMO_INIT"],
                 "sha256": hashlib.sha256(Path(os.environ["DEMO_INIT"]).read_bytes()).hexdigest(),
                 "info": (json.loads(Path(os.environ["DEMO_INIT_INFO"]).read_text())
                          if os.environ["DEMO_INIT_INFO"] else None)}}
       if os.environ["DEMO_INIT"] else {}),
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
