#!/bin/sh
# `cmake --install` takes the unit paths from the install prefix given at
# install time (issue 18, finding 1): --prefix /usr gives units in
# /lib/systemd/system whose ExecStart= and Documentation= name /usr; another
# prefix keeps everything under it. A second install keeps an edited
# /etc/rigd/rigd.toml.
set -u
BUILD=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
check() { # what, command...
  what=$1; shift
  "$@" >/dev/null 2>&1 || { echo "FAIL: $what"; fail=1; }
}
install_to() { # destdir prefix
  DESTDIR=$1 cmake --install "$BUILD" --prefix "$2" >"$T/install.log" 2>&1 ||
    { cat "$T/install.log"; echo "FAIL: cmake --install --prefix $2"; exit 1; }
}

U=$T/usr-root
install_to "$U" /usr
for f in usr/bin/rigd usr/bin/rigctl usr/bin/rigsim lib/systemd/system/rigd.service \
         lib/systemd/system/rigsim.service lib/sysusers.d/rigd.conf lib/tmpfiles.d/rigd.conf \
         lib/sysctl.d/50-rigd.conf etc/rigd/rigd.toml etc/rigd/rigd.toml.example usr/share/doc/rigd/control.md; do
  check "--prefix /usr: /$f installed" test -e "$U/$f"
done
for u in rigd rigsim; do
  unit=$U/lib/systemd/system/$u.service
  check "$u.service: ExecStart=/usr/bin/$u" grep -q "^ExecStart=/usr/bin/$u " "$unit"
  check "$u.service: Documentation in /usr/share/doc/rigd" \
    grep -q "^Documentation=file:///usr/share/doc/rigd/" "$unit"
  if grep -v "^#" "$unit" | grep -n "/usr/local"; then echo "FAIL: $u.service names /usr/local"; fail=1; fi
  # Every path a unit names exists in the installed tree.
  for p in $(sed -n 's|^\(ExecStart\|Documentation\)=\(file://\)\{0,1\}\(/[^ ]*\).*|\3|p' "$unit"); do
    check "$u.service names $p, which is installed" test -e "$U$p"
  done
done
check "the installed rigd.toml checks" "$U/usr/bin/rigd" --config "$U/etc/rigd/rigd.toml" --check
if command -v systemd-analyze >/dev/null 2>&1; then
  out=$(systemd-analyze verify --root="$U" "$U/lib/systemd/system/rigd.service" \
        "$U/lib/systemd/system/rigsim.service" 2>&1)
  if printf '%s\n' "$out" | grep -e "not executable" -e "No such file" -e "Unknown key" \
       -e "Failed to parse"; then
    echo "FAIL: systemd-analyze verify --root"; fail=1
  fi
fi

echo "# edited by the operator" >>"$U/etc/rigd/rigd.toml"
install_to "$U" /usr
check "a second install keeps the operator's rigd.toml" grep -q "edited by the operator" \
  "$U/etc/rigd/rigd.toml"

O=$T/opt-root
install_to "$O" /opt/rigd
check "--prefix /opt/rigd: ExecStart=/opt/rigd/bin/rigd" \
  grep -q "^ExecStart=/opt/rigd/bin/rigd " "$O/opt/rigd/lib/systemd/system/rigd.service"
check "--prefix /opt/rigd: sysusers under the prefix" test -e "$O/opt/rigd/lib/sysusers.d/rigd.conf"

[ $fail -eq 0 ] && echo "OK: units follow the install prefix (/usr, /opt/rigd)"
exit $fail
