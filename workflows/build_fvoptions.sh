#!/usr/bin/env bash
# Compile every fvOption under openfoam_case/src/<name>/ (each with a Make/ folder) into
# build/foam/lib/lib<name>.so, and every utility under openfoam_case/apps/<name>/ into
# build/foam/bin/<name>. Handles zero or many; re-running rebuilds only what changed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=env.sh
. "$root/workflows/env.sh"
command -v wmake >/dev/null || { echo "[build] wmake not found: run workflows/setup.sh" >&2; exit 1; }
mkdir -p "$FOAM_USER_LIBBIN" "$root/build/logs"
n=0
for make_dir in "$root"/openfoam_case/src/*/Make; do
  [ -d "$make_dir" ] || continue
  src="$(dirname "$make_dir")"; name="$(basename "$src")"
  log="$root/build/logs/wmake-$name.log"
  echo "[build] fvOption $name -> $FOAM_USER_LIBBIN (log: $log)"
  (cd "$src" && set +u && wmake libso) >"$log" 2>&1 || { tail -30 "$log"; echo "[build] ERROR: $name failed to compile" >&2; exit 1; }
  n=$((n + 1))
done
echo "[build] $n fvOption(s) built"
m=0
mkdir -p "$FOAM_USER_APPBIN"
for make_dir in "$root"/openfoam_case/apps/*/Make; do
  [ -d "$make_dir" ] || continue
  src="$(dirname "$make_dir")"; name="$(basename "$src")"
  log="$root/build/logs/wmake-$name.log"
  echo "[build] utility $name -> $FOAM_USER_APPBIN (log: $log)"
  (cd "$src" && set +u && wmake) >"$log" 2>&1 || { tail -30 "$log"; echo "[build] ERROR: $name failed to compile" >&2; exit 1; }
  m=$((m + 1))
done
echo "[build] $m utility(ies) built"
