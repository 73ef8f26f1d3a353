#!/usr/bin/env bash
# The demo: a turbulent rigid-wall channel at bulk Re 4500 in the reduced box, started from the
# shipped turbulent state (workflows/states/), run for 15 time units on 2 MPI ranks, then its
# statistics against Moser-Kim-Mansour and the law of the wall. About 5 minutes on 2 cores.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
[ -x .venv/bin/erosim ] || { echo "[demo] .venv missing: run workflows/setup.sh (make setup)" >&2; exit 1; }
out="${1:-runs/demo}"
np="${NP:-2}"
.venv/bin/erosim run workflows/scenes/channel_re4500_demo.toml -o "$out" --np "$np" --report-every 15
.venv/bin/erosim stats "$out" --json "$out/postProcessing/erosim_stats/summary.json"
echo "[demo] figures: $out/postProcessing/erosim_stats/{u_plus,rms_plus,shear_stress}.png"
