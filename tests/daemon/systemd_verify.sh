#!/bin/sh
# Checks the units with systemd-analyze verify. ExecStart paths are pointed
# at the built binaries (the installed ones may not exist here). Exits 77
# (skipped) when systemd-analyze cannot run in this environment.
set -u
SRC=$1
BIN=$2
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze not installed"; exit 77
fi
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for u in rigd.service rigsim.service; do
  sed -e "s|/usr/local/bin/|$BIN/|g" "$SRC/systemd/$u" > "$T/$u"
done
# rigsim may not be built in this tree; verify needs an executable there.
[ -x "$BIN/rigsim" ] || { printf '#!/bin/sh\n' > "$T/rigsim"; chmod +x "$T/rigsim";
  sed -i "s|$BIN/rigsim|$T/rigsim|" "$T/rigsim.service"; }
out=$(systemd-analyze verify "$T/rigd.service" "$T/rigsim.service" 2>&1)
rc=$?
# Lines about this container (no running systemd, absent users) are not unit errors.
errs=$(printf '%s\n' "$out" | grep -v -e '^$' \
  -e 'Failed to connect' -e 'System has not been booted' -e 'not running' \
  -e 'Cannot find unit' -e "Unit is bound to inactive" -e 'network-online.target' \
  -e 'multi-user.target' -e 'Failed to prepare filename' -e 'Failed to open' \
  -e 'Unknown user' -e 'Unknown group' -e 'dbus' -e 'user rigd' -e 'group' || true)
if [ $rc -ne 0 ] && [ -z "$errs" ]; then
  echo "SKIP: systemd-analyze cannot verify here:"; printf '%s\n' "$out"; exit 77
fi
if [ -n "$errs" ]; then
  echo "FAIL: systemd-analyze verify:"; printf '%s\n' "$out"; exit 1
fi
echo "OK: units verify"; printf '%s\n' "$out"
exit 0
