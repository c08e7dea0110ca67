#!/bin/bash
# `rigsim serve` over Modbus RTU on a pty pair (socat), read by an
# independent client (mbpoll in RTU mode) on the other end.
set -euo pipefail
rigsim=$1
command -v socat >/dev/null || { echo "SKIP: socat missing"; exit 77; }
dir=$(mktemp -d /tmp/rig-rtu-XXXXXX)
socat "pty,raw,echo=0,link=$dir/a" "pty,raw,echo=0,link=$dir/b" &
spid=$!
trap 'kill ${pid:-} $spid 2>/dev/null; wait 2>/dev/null || true; rm -rf "$dir"' EXIT
for _ in $(seq 50); do [ -e "$dir/a" ] && [ -e "$dir/b" ] && break; sleep 0.1; done
"$rigsim" serve --modbus "modbus-rtu:$dir/a:115200:8N1" --imu "virtual:rtu" --time-scale 1 --duration 30 &
pid=$!
out=""
for _ in $(seq 50); do
  out=$(mbpoll -m rtu -b 115200 -P none -a 1 -t 4:hex -0 -r 0 -c 8 -1 -o 0.5 "$dir/b" 2>/dev/null) && break
  sleep 0.2
done
echo "$out"
grep -q '^\[0\]:.*0x5247' <<<"$out"
grep -q '^\[6\]:.*0x0102' <<<"$out"
grep -q '^\[7\]:.*0x0304' <<<"$out"
echo "mbpoll over RTU: register map OK"
