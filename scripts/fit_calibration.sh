#!/usr/bin/env bash
# Fit the shipped calibration (hybrid/assets/calibration.json) of the bundled model on
# 378 validation rooms of 20000 points (generator version 4):
#   - the val splits of the model's own training benchmarks: 60 scanner rooms (seed 0) and
#     60 hand-held RGB-D captures turned by a random yaw (seed 1);
#   - 174 scanner rooms (seed 9003) and 84 RGB-D rooms (seed 9004) made for it, at the
#     same knobs, so the rules' and the class biases' choices rest on enough rooms.
# About 12-15 min and 3-5 GB on 2 cores (docs/pipeline.md).
# Usage: scripts/fit_calibration.sh [WORK_DIR]   (default: out/calibration)
#   OUT=FILE writes another file; extra arguments of hybrid calibrate go in CALIBRATE_ARGS.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-.venv/bin/python}
WORK=${1:-out/calibration}
OUT=${OUT:-hybrid/assets/calibration.json}

synth() {  # synth FOLDER ARGS...: generate a data set unless it is there
    local folder=$1; shift
    [ -f "$folder/splits.json" ] || "$PYTHON" -m hybrid.cli.main --quiet synth --out "$folder" \
        --points 20000 --overwrite "$@"
}
synth "$WORK/synth0" --rooms 50 --seed 0
synth "$WORK/synth1_rgbd" --rooms 50 --seed 1 --capture rgbd --yaw random
synth "$WORK/val9003" --rooms 30 --seed 9003 --split 0.04,0.96,0
synth "$WORK/val9004_rgbd" --rooms 15 --seed 9004 --capture rgbd --yaw random --split 0.07,0.93,0
# shellcheck disable=SC2086
"$PYTHON" -m hybrid.cli.main calibrate --split val --out "$OUT" --overwrite \
    --data "$WORK/synth0" "$WORK/synth1_rgbd" "$WORK/val9003" "$WORK/val9004_rgbd" \
    ${CALIBRATE_ARGS:-}
