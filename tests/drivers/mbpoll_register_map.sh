#!/bin/bash
# Independent client: mbpoll reads the emulator's register map over
# loopback TCP (identification, word-order probe, an axis' status).
set -euo pipefail
rigsim=$1
port=$((20000 + ($$ * 17) % 30000))
"$rigsim" serve --modbus "modbus-tcp:127.0.0.1:$port" --imu "virtual:mbpoll" --time-scale 1 --duration 30 &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
for i in $(seq 50); do
  out=$(mbpoll -m tcp -p "$port" -a 1 -t 4:hex -0 -r 0 -c 8 -1 127.0.0.1 2>/dev/null) && break
  sleep 0.1
done
echo "$out"
# -0: addresses are 0-based. Registers 0..7: vendor, model, major, minor, axes, bits, probe.
grep -q '^\[0\]:.*0x5247' <<<"$out"
grep -q '^\[2\]:.*0x0001' <<<"$out"
grep -q '^\[4\]:.*0x0003' <<<"$out"
grep -q '^\[6\]:.*0x0102' <<<"$out"
grep -q '^\[7\]:.*0x0304' <<<"$out"
# The word-order probe read as a 32-bit integer, big-endian words (mbpoll -B).
probe=$(mbpoll -m tcp -p "$port" -a 1 -t 4:int -B -0 -r 6 -c 1 -1 127.0.0.1)
echo "$probe"
grep -q '16909060' <<<"$probe"   # 0x01020304
# A write to a read-only register is refused with an exception.
if mbpoll -m tcp -p "$port" -a 1 -t 4 -0 -r 0 -1 127.0.0.1 7 >/dev/null 2>&1; then
  echo "write to read-only register 0 was accepted" >&2; exit 1
fi
echo "mbpoll: register map OK"
