#!/usr/bin/env bash
# Execute every research notebook (or those named) and render it to docs/notebooks/*.html.
# Run from anywhere; uses the python on PATH (e.g. the project's virtual environment) with
# this checkout first on PYTHONPATH.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
export PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}"
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
exec python "$root/scripts/render_notebooks.py" "$@"
