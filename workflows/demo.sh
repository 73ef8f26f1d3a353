#!/usr/bin/env bash
# The demo: turbulent erosion of the thesis's soft plate, on the thesis's lattice, in the reduced
# box (scene channel_erosion_demo.toml): the flow starts from the shipped turbulent state over
# the plate, spins up 50 windows with the plate held, then the loads rise over 4 time units and
# the plate deforms, cracks and sheds particles from its surface until t = 7.6; then the run's
# report (erosim report) and its erosion law (erosim law: determined, or why not);
# docs/results.md, "The demo and the tests", says how long it took.
#   workflows/demo.sh [RUN_DIR]        (default runs/demo-DATE; NP=1 for one core)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
[ -x .venv/bin/erosim ] || { echo "[demo] .venv missing: run workflows/setup.sh (make setup)" >&2; exit 1; }
out="${1:-runs/demo-$(date +%Y%m%d-%H%M%S)}"
np="${NP:-2}"
if [ -e "$out/history.h5" ]; then
  echo "[demo] $out holds a run already: give another folder (nothing was changed)" >&2
  exit 1
fi
.venv/bin/erosim run workflows/scenes/channel_erosion_demo.toml -o "$out" --np "$np"
.venv/bin/erosim report "$out" -o "$out/report"
.venv/bin/erosim law "$out" -o "$out/law"  # tau_c and k_d, determined or why not
echo "[demo] report: $out/report/report.md (figures beside it); history: $out/history.h5"
