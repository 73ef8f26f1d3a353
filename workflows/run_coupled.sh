#!/usr/bin/env bash
# A coupled erosion run as three separate commands, the way a cluster job script starts them:
# the coupler (listens), OpenFOAM under mpirun with N ranks, and the peridynamics solid process.
#
#   workflows/run_coupled.sh SCENE.toml RUN_DIR [NP]
#
# Logs: RUN_DIR/log.coupler, RUN_DIR/log.pimpleFoam, RUN_DIR/log.solid. If any of the three dies,
# the other two notice (closed socket, timeout) and end with a message; continue with
#   workflows/run_coupled.sh SCENE.toml RUN_DIR NP --restart
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scene="$(realpath "${1:?usage: run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart]}")"
run="${2:?usage: run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart]}"
np="${3:-1}"
restart="${4:-}"
. "$root/workflows/env.sh"
erosim="$root/.venv/bin/erosim"
[ -x "$erosim" ] || { echo "[run] $erosim missing: run workflows/setup.sh" >&2; exit 1; }
command -v pimpleFoam >/dev/null || { echo "[run] pimpleFoam not found (OpenFOAM v1912)" >&2; exit 1; }
[ -f "$root/build/foam/lib/libimmersedBoundaryForce.so" ] || { echo "[run] the IBM fvOption is not built: workflows/build_fvoptions.sh" >&2; exit 1; }

if [ -z "$restart" ]; then
  "$erosim" case "$scene" -o "$run" --np "$np"
fi
cd "$run"
py="$root/.venv/bin/python"
# Every step below asks erosim's Python, so that this script starts the fluid as `erosim run` does.
solid_args=()
if [ -n "$restart" ]; then
  # a parallel fluid writes its checkpoints into processor*/: bring them to the case first,
  # then the solid restarts from the latest checkpoint that is complete (coupler, solid, fluid)
  "$py" -m coupler.foam.run finish .
  solid_checkpoint=$("$py" -m coupler.coupling.checkpoint .) \
    || { echo "[run] no complete checkpoint in $run to restart from" >&2; exit 1; }
  solid_args=(--restart "$solid_checkpoint")
fi

# 1. the coupler: it creates the sockets in exchange/ and waits for both solvers
"$erosim" run "$scene" -o . --np "$np" --attach $restart > log.coupler 2>&1 &
coupler=$!
sleep 2  # the coupler sets a restart's time folders aside before the fluid is decomposed
# 2. the fluid: mesh if missing, decomposition, the earlier log kept; then pimpleFoam
#    (connects to exchange/fluid.sock)
"$py" -m coupler.foam.run prepare . --np "$np"
if [ "$np" -gt 1 ]; then
  fluid_cmd=(mpirun -np "$np" pimpleFoam -parallel)
else
  fluid_cmd=(pimpleFoam)
fi
"${fluid_cmd[@]}" > log.pimpleFoam 2>&1 &
fluid=$!
# 3. the solid (connects to exchange/solid.sock)
"$root/.venv/bin/erosim-solid-server" . "${solid_args[@]}" > log.solid 2>&1 &
solid=$!

status=0
wait "$coupler" || status=$?
wait "$fluid" || true
wait "$solid" || true
if [ "$np" -gt 1 ]; then
  "$py" -m coupler.foam.run finish . || echo "[run] reconstructing the new times failed: see log.reconstructPar" >&2
fi
if [ "$status" -ne 0 ]; then
  echo "[run] the coupler ended with status $status; last lines of log.coupler:" >&2
  tail -15 log.coupler >&2
fi
exit "$status"
