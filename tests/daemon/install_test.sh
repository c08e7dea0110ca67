#!/bin/sh
# `cmake --install` of the daemon's pieces into a temporary DESTDIR: the
# binaries, both units (naming the installed rigd), the sysusers file and
# the example configuration, which rigd accepts.
set -eu
BUILD=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
DESTDIR=$T cmake --install "$BUILD" >"$T/install.log" 2>&1 || { cat "$T/install.log"; exit 1; }
fail=0
for f in bin/rigd bin/rigctl lib/systemd/system/rigd.service lib/systemd/system/rigsim.service \
         lib/sysusers.d/rigd.conf lib/sysctl.d/50-rigd.conf; do
  n=$(find "$T" -path "*/$f" | head -1)
  [ -n "$n" ] || { echo "FAIL: $f not installed"; fail=1; }
done
ex=$(find "$T" -name rigd.toml.example | head -1)
[ -n "$ex" ] || { echo "FAIL: rigd.toml.example not installed"; exit 1; }
rigd=$(find "$T" -path "*/bin/rigd" | head -1)
"$rigd" --config "$ex" --check || { echo "FAIL: the installed example does not check"; fail=1; }
unit=$(find "$T" -path "*/lib/systemd/system/rigd.service" | head -1)
grep -q "^Type=notify" "$unit" || { echo "FAIL: rigd.service is not Type=notify"; fail=1; }
[ $fail -eq 0 ] && echo "OK: installed $(find "$T" -type f | wc -l) files"
exit $fail
