#!/usr/bin/env bash
# A coupled erosion run as three separate commands, the way a cluster job script starts them:
# the coupler (listens), OpenFOAM under mpirun with N ranks, and the peridynamics solid process.
#
#   workflows/run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart]
#
# Logs: RUN_DIR/log.coupler, RUN_DIR/log.pimpleFoam, RUN_DIR/log.solid. If any of the three dies,
# the other two notice (closed socket, timeout) and end with a message; continue with
#   workflows/run_coupled.sh SCENE.toml RUN_DIR NP --restart
# which goes on from the latest complete checkpoint (coupler, solid and fluid), as the coupler's
# Python decides it (`python -m coupler.coupling.checkpoint RUN_DIR` prints its solid file).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scene="$(realpath "${1:?usage: run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart]}")"
run="${2:?usage: run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart]}"
np="${3:-1}"
restart="${4:-}"
. "$root/workflows/env.sh"
# whatever this script started and still runs when it leaves (an error) is stopped
cleanup() { for pid in ${coupler:-} ${fluid:-} ${solid:-}; do kill "$pid" 2>/dev/null || true; done; }
trap cleanup EXIT
erosim="$root/.venv/bin/erosim"
[ -x "$erosim" ] || { echo "[run] $erosim missing: run workflows/setup.sh" >&2; exit 1; }
command -v pimpleFoam >/dev/null || { echo "[run] pimpleFoam not found (OpenFOAM v1912)" >&2; exit 1; }
[ -f "$root/build/foam/lib/libimmersedBoundaryForce.so" ] || { echo "[run] the IBM fvOption is not built: workflows/build_fvoptions.sh" >&2; exit 1; }

case "$restart" in
  "") "$erosim" case "$scene" -o "$run" --np "$np" ;;
  --restart) [ -f "$run/erosim_case.json" ] || { echo "[run] --restart: $run holds no coupled run to continue" >&2; exit 1; } ;;
  *) echo "[run] unknown option '$restart' (usage: run_coupled.sh SCENE.toml RUN_DIR [NP] [--restart])" >&2; exit 1 ;;
esac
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

# 1. the coupler: it takes a restart's fluid back to the checkpoint (later times set aside,
#    processor folders removed), says that it waits for the solvers, and opens their channels
"$erosim" run "$scene" -o . --np "$np" --attach $restart > log.coupler 2>&1 &
coupler=$!
# the fluid is prepared (decomposed) only once the coupler has done with the time folders
waited=0
until grep -q "waiting for the solid and the fluid to connect" log.coupler 2>/dev/null; do
  if ! kill -0 "$coupler" 2>/dev/null; then
    wait "$coupler" || true
    echo "[run] the coupler ended before the solvers started; last lines of log.coupler:" >&2
    tail -15 log.coupler >&2
    exit 1
  fi
  if [ "$waited" -ge 1200 ]; then  # 120 s
    echo "[run] the coupler did not get ready within 120 s; see log.coupler" >&2
    kill "$coupler" 2>/dev/null || true
    exit 1
  fi
  sleep 0.1
  waited=$((waited + 1))
done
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
