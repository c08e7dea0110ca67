#!/usr/bin/env bash
# Every program prints a real --help and exits 0; a bad flag exits 2.
set -u
bin="$1"; fail=0
for p in rigd rigctl rigsim rigcal; do
  out=$("$bin/$p" --help 2>&1); rc=$?
  if [ $rc -ne 0 ] || ! grep -qi "usage" <<<"$out"; then echo "FAIL: $p --help (rc=$rc)"; fail=1; fi
  "$bin/$p" --no-such-flag >/dev/null 2>&1; rc=$?
  if [ $rc -ne 2 ]; then echo "FAIL: $p --no-such-flag exit $rc, expected 2"; fail=1; fi
done
[ $fail -eq 0 ] && echo "all programs answer --help"
exit $fail
