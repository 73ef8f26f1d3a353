#!/usr/bin/env bash
# Print a deb-src entry (deb822) for Debian bookworm main that reuses the URIs (and keyring) of
# this machine's own configured bookworm sources, so that a local mirror or proxy keeps working;
# print nothing when the machine already has a bookworm deb-src entry, and fail with a message
# when it has no bookworm main source at all. Reads /etc/apt/sources.list, *.list and *.sources
# (APT_DIR overrides /etc/apt, for tests).
#   workflows/deb_src_entry.sh > /etc/apt/sources.list.d/erosim-deb-src.sources
set -euo pipefail
apt_dir="${APT_DIR:-/etc/apt}"
files=()
[ -f "$apt_dir/sources.list" ] && files+=("$apt_dir/sources.list")
for f in "$apt_dir"/sources.list.d/*.list "$apt_dir"/sources.list.d/*.sources; do
  [ -f "$f" ] && files+=("$f")
done
[ ${#files[@]} -gt 0 ] || { echo "no apt sources under $apt_dir" >&2; exit 1; }
# One line per configured entry: TYPES|URI|SUITES|COMPONENTS|SIGNED_BY, from both formats.
entries=$(awk '
  function flush() { if (types != "") print types "|" uris "|" suites "|" comps "|" key; types = uris = suites = comps = key = "" }
  FNR == 1 { flush() }
  /^[[:space:]]*#/ { next }
  FILENAME ~ /\.sources$/ {
    if ($0 ~ /^[[:space:]]*$/) { flush(); next }
    field = tolower($1); sub(/:$/, "", field); $1 = ""; sub(/^[[:space:]]+/, "")
    if (field == "types") types = $0; else if (field == "uris") uris = $0
    else if (field == "suites") suites = $0; else if (field == "components") comps = $0
    else if (field == "signed-by") key = $0
    next
  }
  /^[[:space:]]*deb(-src)?[[:space:]]/ {
    t = $1; k = ""; i = 2
    if ($2 ~ /^\[/) { while (i <= NF && $i !~ /\]$/) { if ($i ~ /signed-by=/) { k = $i; sub(/.*signed-by=/, "", k); sub(/\]$/, "", k) } i++ }
                      if ($i ~ /signed-by=/) { k = $i; sub(/.*signed-by=/, "", k); sub(/\]$/, "", k) } i++ }
    c = ""; for (j = i + 2; j <= NF; j++) c = c " " $j
    print t "|" $i "|" $(i + 1) "|" c "|" k
  }
  END { flush() }' "${files[@]}")
has() { printf '%s\n' "$2" | tr ' ' '\n' | grep -qx "$1"; }
uris=() key=""
while IFS='|' read -r types uri suites comps signed; do
  [ -n "$types" ] || continue
  has bookworm "$suites" && has main "$comps" || continue
  if has deb-src "$types"; then exit 0; fi  # the machine has one already
  if has deb "$types"; then
    for u in $uri; do uris+=("$u"); done
    [ -z "$key" ] && key="$signed"
  fi
done <<< "$entries"
[ ${#uris[@]} -gt 0 ] || { echo "no 'deb' source for bookworm main in ${files[*]}: add one (or a deb-src entry) first" >&2; exit 1; }
printf 'Types: deb-src\nURIs: %s\nSuites: bookworm\nComponents: main\n' "${uris[*]}"
[ -n "$key" ] && printf 'Signed-By: %s\n' "$key"
exit 0
