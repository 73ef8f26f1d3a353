#!/usr/bin/env bash
# erosim set-up on Debian 12 (bookworm), safe to re-run:
#   1. Debian's openfoam (v1912) and OpenMPI binaries;
#   2. OpenFOAM v1912 headers and wmake from Debian's *source* package (the binary package ships none);
#   3. every fvOption under openfoam_case/src/ compiled into build/foam/lib (zero or many);
#   4. a Python virtual environment (.venv) with erosim installed.
# Needs root or sudo for step 1. Each step is skipped when its result is already there.
# Environment: EROSIM_SKIP_APT=1 skips step 1 (for machines where OpenFOAM is already installed).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# The Python of the caller's PATH (env.sh below puts Debian's /usr/bin first); PYTHON overrides.
python="${PYTHON:-$(command -v python3 || true)}"
log_dir="$root/build/logs"
mkdir -p "$log_dir"
say() { printf '[setup] %s\n' "$*"; }
fail() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else fail "need root or sudo for: $*"; fi; }

foam_version="1912.200626"
third_party="$root/third_party"
foam_tree="$third_party/openfoam-$foam_version"

# --- 1. Debian packages -------------------------------------------------------------------------
apt_packages=(openfoam openmpi-bin g++ make bzip2 dpkg-dev)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${EROSIM_SKIP_APT:-0}" != 1 ] && [ ${#missing[@]} -gt 0 ]; then
  say "installing Debian packages: ${missing[*]} (log: $log_dir/apt.log)"
  as_root apt-get update >"$log_dir/apt.log" 2>&1 || { tail -20 "$log_dir/apt.log"; fail "apt-get update failed"; }
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" \
    >>"$log_dir/apt.log" 2>&1 || { tail -20 "$log_dir/apt.log"; fail "apt-get install failed"; }
fi
installed_version=$(dpkg-query -W -f='${Version}' openfoam 2>/dev/null || true)
case "$installed_version" in
  "$foam_version"*) say "openfoam $installed_version present" ;;
  *) fail "openfoam $foam_version is required (found '${installed_version:-none}'): the headers must match the binaries exactly" ;;
esac

# --- 2. headers and wmake from the source package ------------------------------------------------
if [ ! -f "$foam_tree/.erosim-extracted" ]; then
  mkdir -p "$third_party"
  tarball="$third_party/openfoam_$foam_version.orig.tar.bz2"
  if [ ! -f "$tarball" ]; then
    src_list=/etc/apt/sources.list.d/erosim-deb-src.sources
    # a deb-src entry with the URIs of the machine's own bookworm sources (a mirror or proxy
    # keeps working); none is added when the machine has one already
    entry=$("$root/workflows/deb_src_entry.sh") || fail "cannot derive a deb-src entry from /etc/apt (see above)"
    if [ ! -f "$src_list" ] && [ -n "$entry" ]; then
      say "adding a deb-src entry for bookworm main ($src_list)"
      printf '%s\n' "$entry" | as_root tee "$src_list" >/dev/null
      as_root apt-get update >>"$log_dir/apt.log" 2>&1 || { tail -20 "$log_dir/apt.log"; fail "apt-get update (deb-src) failed"; }
    fi
    say "downloading the openfoam source package (45 MB)"
    (cd "$third_party" && apt-get source --download-only "openfoam=$foam_version-1" >"$log_dir/apt-source.log" 2>&1) \
      || (cd "$third_party" && apt-get source --download-only openfoam >>"$log_dir/apt-source.log" 2>&1) \
      || { tail -20 "$log_dir/apt-source.log"; fail "apt-get source openfoam failed (is there a deb-src entry?)"; }
    rm -f "$third_party"/openfoam_*.dsc "$third_party"/openfoam_*.debian.tar.*
  fi
  say "extracting src/, wmake/, etc/, bin/ from the source tarball"
  rm -rf "$foam_tree.tmp" && mkdir -p "$foam_tree.tmp"
  tar xjf "$tarball" -C "$foam_tree.tmp" --strip-components=1 \
    --wildcards '*/src/*' '*/wmake/*' '*/etc/*' '*/bin/*' '*/META-INFO/*'
  rm -rf "$foam_tree" && mv "$foam_tree.tmp" "$foam_tree"
  touch "$foam_tree/.erosim-extracted"
fi

# shellcheck source=env.sh
EROSIM_FOAM_TREE="$foam_tree" . "$root/workflows/env.sh"

if [ ! -f "$foam_tree/.erosim-wmake-built" ]; then
  say "building wmake and the lnInclude folders"
  (set +u; "$WM_DIR/src/Allmake") >"$log_dir/wmake.log" 2>&1 || { tail -20 "$log_dir/wmake.log"; fail "wmake build failed"; }
  for lib in OpenFOAM OSspecific/POSIX finiteVolume meshTools fvOptions; do
    (set +u; wmakeLnInclude -u "$FOAM_SRC/$lib") >>"$log_dir/wmake.log" 2>&1 \
      || { tail -20 "$log_dir/wmake.log"; fail "wmakeLnInclude $lib failed"; }
  done
  touch "$foam_tree/.erosim-wmake-built"
fi

# --- 3. the project's fvOptions -----------------------------------------------------------------
"$root/workflows/build_fvoptions.sh"

# --- 4. Python environment ----------------------------------------------------------------------
venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
  say "creating the Python virtual environment $venv"
  [ -n "$python" ] || fail "python3 not found (set PYTHON=/path/to/python3.11)"
  "$python" -m venv "$venv" || fail "$python -m venv failed (install python3-venv)"
fi
stamp="$venv/.erosim-installed"
if [ ! -f "$stamp" ] || [ "$root/pyproject.toml" -nt "$stamp" ]; then
  say "installing erosim into $venv (log: $log_dir/pip.log)"
  "$venv/bin/pip" install -q --upgrade pip >"$log_dir/pip.log" 2>&1 || true
  "$venv/bin/pip" install -e "$root[test]" >>"$log_dir/pip.log" 2>&1 || { tail -20 "$log_dir/pip.log"; fail "pip install failed"; }
  touch "$stamp"
fi
say "ready: source workflows/env.sh, then use $venv/bin/erosim"
