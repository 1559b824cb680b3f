#!/usr/bin/env bash
# Mine the default rules file (hybrid/assets/rules_default.json) from the training split
# of the synthetic benchmark: 50 rooms per scene type, 20000 points per room, seed 0.
# The relationship sample is written beside the data for review (docs/rules.md).
# Usage: scripts/make_default_rules.sh [WORK_DIR]   (default: out/default_rules)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-.venv/bin/python}
WORK=${1:-out/default_rules}

# the same benchmark as the demo model (scripts/train_demo_model.sh), so that model and
# rules describe the same training rooms; DATA= reuses an existing copy of it
DATA=${DATA:-$WORK/synthetic}
[ -f "$DATA/splits.json" ] || "$PYTHON" -m hybrid.cli.main --quiet synth --out "$DATA" \
    --rooms 50 --points 20000 --seed 0 --overwrite
"$PYTHON" -m hybrid.cli.main rules mine --data "$DATA" --split train \
    --out hybrid/assets/rules_default.json --relationship-out "$WORK/relationship.yaml" \
    --overwrite
"$PYTHON" -m hybrid.cli.main rules show hybrid/assets/rules_default.json
