# erosim environment for Debian's OpenFOAM v1912: source this file (bash).
#
# Debian's /usr/share/openfoam/etc/bashrc calls bin/foamEtcFile, which Debian does not ship, so
# sourcing it leaves WM_PROJECT_DIR unusable and solvers stop with "Could not find mandatory etc
# entry 'controlDict'". Here the environment comes from the etc/ tree of the matching source
# package (extracted by workflows/setup.sh into third_party/), which is complete, while the
# binaries and libraries stay Debian's (/usr/bin, /usr/lib). The project's own fvOption libraries
# live in build/foam/lib, first on LD_LIBRARY_PATH.
_erosim_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export EROSIM_ROOT="$_erosim_root"
export EROSIM_FOAM_TREE="${EROSIM_FOAM_TREE:-$_erosim_root/third_party/openfoam-1912.200626}"
export USER="${USER:-$(id -un)}"
if [ ! -f "$EROSIM_FOAM_TREE/etc/bashrc" ]; then
  echo "[env] OpenFOAM source tree missing at $EROSIM_FOAM_TREE: run workflows/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
_erosim_had_u=0; case "$-" in *u*) _erosim_had_u=1; set +u ;; esac
# shellcheck disable=SC1091
. "$EROSIM_FOAM_TREE/etc/bashrc" WM_MPLIB=SYSTEMOPENMPI WM_COMPILER=Gcc WM_PRECISION_OPTION=DP WM_LABEL_SIZE=32 >/dev/null 2>&1 || true
[ "$_erosim_had_u" = 1 ] && set -u
unset _erosim_had_u
export FOAM_USER_LIBBIN="$_erosim_root/build/foam/lib"
export FOAM_USER_APPBIN="$_erosim_root/build/foam/bin"
# Debian's binaries and libraries first (the source tree has none built), the project's libraries first of all.
export PATH="/usr/bin:$FOAM_USER_APPBIN:$PATH:$WM_PROJECT_DIR/wmake"
export LD_LIBRARY_PATH="$FOAM_USER_LIBBIN:/usr/lib/openfoam:${LD_LIBRARY_PATH:-}"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# A rank that waits in MPI yields its core instead of spinning on it. The longest wait, the other
# ranks' for the master while the coupler and the solid work, sleeps in the option itself
# (markerWindow::shareStop); this covers the short ones inside the solver. Set it to 0 to spin.
export OMPI_MCA_mpi_yield_when_idle="${OMPI_MCA_mpi_yield_when_idle:-1}"
unset _erosim_root
