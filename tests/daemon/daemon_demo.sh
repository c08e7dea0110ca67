#!/usr/bin/env bash
# The daemon demo: the emulated rig, rigd and rigctl as separate processes
# on loopback; runs the equal-interval plan with its progress bar and prints
# the calibration against the emulator's truth.
#   tests/daemon/daemon_demo.sh [BUILD_DIR] [TIME_SCALE]
# The rig is `rigsim serve --scenario paper` (the paper's site, errors, noise).
set -euo pipefail
BUILD=${1:-build}
SCALE=${2:-200}
B=$(cd "$BUILD/bin" && pwd)
T=$(mktemp -d /tmp/rigd-demo-XXXXXX)
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
MB=$(port); CAN=$(port)
cleanup() { kill "${RIGD:-}" "${EMU:-}" 2>/dev/null || true; wait 2>/dev/null || true; }
trap cleanup EXIT
cat >"$T/rigd.toml" <<TOML
[rig]
turntable = "modbus-tcp:127.0.0.1:$MB"
imu = "socketcand:127.0.0.1:$CAN:can0"
gpio = "emulated"
imu_rate_hz = 100
table_poll_s = 0.002
[site]
latitude_deg = 45.0
gravity_mps2 = 9.8
earth_rate_dph = 15.04107
[plan]
align_s = 30
dwell_s = 30
rate_dps = 1
accel_dps2 = 5
move_rate_dps = 10
[storage]
dir = "$T/runs"
[control]
unix = "$T/rigd.sock"
TOML
"$B/rigsim" serve --scenario paper --modbus "modbus-tcp:127.0.0.1:$MB" --imu "socketcand:127.0.0.1:$CAN:can0" \
  --time-scale "$SCALE" --imu-rate 100 --truth-out "$T/truth.json" 2>"$T/emulator.log" &
EMU=$!
sleep 0.5
"$B/rigd" --config "$T/rigd.toml" >"$T/rigd.log" 2>&1 &
RIGD=$!
for _ in $(seq 100); do "$B/rigctl" --socket "$T/rigd.sock" status >/dev/null 2>&1 && break; sleep 0.1; done
"$B/rigctl" --socket "$T/rigd.sock" start --watch
RUN=$("$B/rigctl" --socket "$T/rigd.sock" runs --json | python3 -c 'import json,sys; print(json.load(sys.stdin)[0]["dir"])')
"$B/rigctl" --socket "$T/rigd.sock" status | head -2
if [ -x "$B/rigcal" ]; then
  "$B/rigcal" solve "$RUN" --truth "$T/truth.json"
else
  "$B/rigctl" --socket "$T/rigd.sock" result
fi
echo "run directory: $RUN"
