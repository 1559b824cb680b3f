#!/usr/bin/env bash
# Mine the default rules file (hybrid/assets/rules_default.json) from the training split
# of the synthetic benchmark: 20 rooms per scene type, 30000 points per room, seed 0.
# The relationship sample is written beside the data for review (docs/rules.md).
# Usage: scripts/make_default_rules.sh [WORK_DIR]   (default: out/default_rules)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-.venv/bin/python}
WORK=${1:-out/default_rules}

"$PYTHON" -c "from hybrid.data.synthetic import write_benchmark; \
write_benchmark('$WORK/synthetic', rooms_per_scene=20, seed=0, points=30000, overwrite=True)"
"$PYTHON" -m hybrid.cli.main rules mine --data "$WORK/synthetic" --split train \
    --out hybrid/assets/rules_default.json --relationship-out "$WORK/relationship.yaml" \
    --overwrite
"$PYTHON" -m hybrid.cli.main rules show hybrid/assets/rules_default.json
