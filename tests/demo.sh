#!/usr/bin/env bash
# The main job, end to end: the emulated rig (`rigsim serve`: turntable over
# Modbus TCP, IMU over socketcand, on loopback), the daemon rigd, and rigctl
# starting the equal-interval plan and watching it with its progress bar;
# then the calibration printed against the emulator's truth.
set -euo pipefail
build="${1:-build}"
exec "$(dirname "$0")/daemon/daemon_demo.sh" "$build" "${RIG_DEMO_TIME_SCALE:-200}"
