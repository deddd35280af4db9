#!/usr/bin/env bash
# ctest Install.IntoAStagingRoot: `cmake --install` into a staging root (DESTDIR, so nothing
# lands on the machine) puts the tdctm command, the shipped actors, the drawing scripts and the
# Python module there, and the installed command runs.
set -euo pipefail
build="$1"
stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
DESTDIR="$stage" cmake --install "$build" > "$stage.log" 2>&1 || { cat "$stage.log" >&2; exit 1; }
prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
bin="$stage$prefix/bin/tdctm"
[ -x "$bin" ] || { echo "install: no tdctm at $bin" >&2; exit 1; }
"$bin" --version | grep -q "^tdctm " || { echo "install: the installed tdctm does not run" >&2; exit 1; }
n=$(ls "$stage$prefix/share/tdctm/models/"*.actor 2>/dev/null | wc -l)
[ "$n" -ge 1 ] || { echo "install: no shipped actor under $prefix/share/tdctm/models" >&2; exit 1; }
for f in plot.py report.py; do
  [ -x "$stage$prefix/share/tdctm/scripts/$f" ] || { echo "install: no $f under $prefix/share/tdctm/scripts" >&2; exit 1; }
done
if ls "$build"/python/tdctm*.so > /dev/null 2>&1; then
  find "$stage" -name 'tdctm*.so' | grep -q . || { echo "install: no Python module" >&2; exit 1; }
fi
rm -f "$stage.log"
echo "Install: ok ($n actors)"
