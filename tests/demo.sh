#!/usr/bin/env bash
# The main job, end to end on emulated data: record the paper scenario with
# the emulator, calibrate it offline, print the result against the truth.
set -euo pipefail
build="${1:-build}"
out="${RIG_DEMO_DIR:-/tmp/rig-demo}"
rm -rf "$out"; mkdir -p "$out"
"$build/bin/rigsim" record --scenario paper --seed 1 -o "$out/run"
"$build/bin/rigcal" solve "$out/run" -o "$out/calibration.json" --truth "$out/run/truth.json"
echo "demo: run in $out/run, calibration in $out/calibration.json"
