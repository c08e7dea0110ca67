#!/bin/sh
# Runs inside the qemu guest of run_vcan_qemu.sh --imu-fd-hil (chrooted in
# the host root, vcan0 up at MTU 72, lo up): rigd itself reading the IMU
# at 2 kHz as rig-imu-canfd/1 (one 48-byte CAN FD frame a sample,
# proto/imu-fd.dbc + proto/imu-fd-map.toml) from SocketCAN vcan0, sent by
# rigsim serve in real time (time scale 1); the turntable is rigsim
# serve's Modbus TCP on the guest's loopback. A two-step plan (about 30 s
# of sensor time) run by rigctl start --watch, candump -t z capturing
# vcan0. Checks:
#   - the run completed;
#   - imu.csv has every sample of its span: rows = span * 2000 + 1, and
#     rigd counted no gap, lost or bad sample (outcome.json, status);
#   - candump logged one FD frame (id 110, 48 bytes) a sample: no counter
#     gap over the whole capture, as many as the emulator sent, and exactly
#     imu.csv's rows within imu.csv's span (by the frames' time_us).
# Binaries, DBC and map in /tmp/rig-bin. Exit 0 = all good.
cd /tmp || exit 90
. /tmp/rig-bin/guest_rig.sh
BUS=socketcan:vcan0
RATE=2000
TT=modbus-tcp:127.0.0.1:1502

# A plan of one position and two 45 deg turns of the outer axis.
mkdir -p /tmp/plans
cat >/tmp/plans/fd-short.toml <<EOT
name = "fd-short"
[[position]]
outer_deg = 0
middle_deg = 0
inner_deg = 0
  [[position.rotation]]
  axis = "outer"
  angle_deg = 45
  repeat = 2
EOT

# An 8 MiB receive buffer: with the default one (208 KiB, a fraction of a
# second at 2 kHz) candump lost frames whenever the guest held it back (608
# in a row in one run).
timeout 600 candump -t z -r 8388608 vcan0 >/tmp/fd-candump.txt 2>&1 &
dump=$!
sleep 0.5
# The sender on one vCPU: vcan queues each frame on the sending CPU's
# backlog, so a sender that migrates between the 2 vCPUs can have two
# frames delivered swapped (seen: rigd counted 203 samples lost and its
# time base jumped by a time_us wrap; candump saw 3 counter jumps).
taskset -c 0 $B/rigsim serve --scenario paper --turntable "$TT" --imu "$BUS" --time-scale 1 \
  --imu-rate $RATE --imu-dbc $B/imu-fd.dbc --imu-map $B/imu-fd-map.toml \
  --truth-out /tmp/truth.json >/tmp/emu.log 2>&1 &
emu=$!
cat >/tmp/rigd.toml <<EOT
[rig]
turntable = "$TT"
imu = "$BUS"
imu_dbc = "$B/imu-fd.dbc"
imu_map = "$B/imu-fd-map.toml"
gpio = "emulated"
imu_rate_hz = $RATE
# A guest starved by a loaded host stops the emulator for a second or two
# (then it sends the samples late, none lost): not an IMU dropout here.
imu_timeout_s = 5
table_poll_s = 0.02
preflight_s = 2
[plan]
name = "fd-short"
dir = "/tmp/plans"
align_s = 5.5
dwell_s = 5.5
rate_dps = 20
accel_dps2 = 10
move_rate_dps = 10
EOT
rigd_common_sections >>/tmp/rigd.toml
start_rigd
run_plan RIG-IMU-FD 300
$B/rigctl --socket /tmp/rigd.sock --json status >/tmp/status.json 2>&1
stop_rig

fail() {
  echo "FAIL: $1"
  [ $rc -eq 0 ] && rc=$2
}
report_run

run=$(ls -d /tmp/runs/*/ 2>/dev/null | tail -1)
run=${run%/}
[ -n "$run" ] && [ -f "$run/imu.csv" ] || {
  fail "no run directory with imu.csv in /tmp/runs" 6
  exit $rc
}
# rigd's counters: the run's outcome and the stream's health after it.
field() { sed -n "s/.*\"$1\": *\([0-9]*\).*/\1/p" "$2" | head -1; }
oc_gaps=$(field gaps "$run/outcome.json")
oc_samples=$(field samples "$run/outcome.json")
st=$(tr ',' '\n' </tmp/status.json)
st_gaps=$(echo "$st" | sed -n 's/.*"gaps": *\([0-9]*\).*/\1/p' | head -1)
st_lost=$(echo "$st" | sed -n 's/.*"lost": *\([0-9]*\).*/\1/p' | head -1)
st_bad=$(echo "$st" | sed -n 's/.*"bad": *\([0-9]*\).*/\1/p' | head -1)
echo "RIG-IMU-FD rigd: outcome.json stream samples ${oc_samples:-?} gaps ${oc_gaps:-?}; status gaps ${st_gaps:-?} lost ${st_lost:-?} bad ${st_bad:-?}"
echo "---- outcome.json stream"
grep -A6 '"stream"' "$run/outcome.json"
# rigd got its 4 MiB receive buffer (no link warning at start).
! grep -q "receive buffer" /tmp/rigd.log ||
  fail "rigd: $(grep -m1 'receive buffer' /tmp/rigd.log)" 7
[ "${oc_gaps:-x}" = 0 ] || fail "outcome.json: stream gaps ${oc_gaps:-missing}, want 0" 7
[ "${st_gaps:-x}" = 0 ] && [ "${st_lost:-x}" = 0 ] && [ "${st_bad:-x}" = 0 ] ||
  fail "rigd status: gaps ${st_gaps:-?} lost ${st_lost:-?} bad ${st_bad:-?}, want 0 0 0" 7

# imu.csv: rows = span * rate + 1 (every sample of its span; t_s on the
# emulator's k / rate grid), and no step longer than 1.5 periods.
awk -F, -v rate=$RATE 'NR == 2 { t0 = $1 } NR > 2 && $1 - tp > 1.5 / rate { g++ }
  NR > 1 { tp = $1; n++ }
  END { span = tp - t0; want = int(span * rate + 0.5) + 1
        printf "%d %.6f %.6f %d %d\n", n, t0, tp, want, g + 0 }' "$run/imu.csv" >/tmp/imu-span.txt
read rows t_first t_last want csv_gaps </tmp/imu-span.txt
echo "RIG-IMU-FD imu.csv: $rows rows over t_s $t_first .. $t_last, span * $RATE + 1 = $want, steps > 1.5 periods: $csv_gaps"
[ "$rows" -gt $((10 * RATE)) ] || fail "imu.csv has only $rows rows (under 10 s at $RATE Hz)" 8
[ "$rows" -eq "$want" ] && [ "$csv_gaps" -eq 0 ] || fail "imu.csv misses samples of its span" 8

# candump -t z: "(000.000500)  vcan0  110  [48]  B0 B1 ... B47"; counter =
# bytes 24..25, time_us = bytes 26..29 (little-endian).
awk -v t0="$t_first" -v t1="$t_last" '
  function hex(s,   i, v) { v = 0; s = toupper(s)
    for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789ABCDEF", substr(s, i, 1)) - 1
    return v }
  $3 == "110" {
    n++
    if ($4 != "[48]") bad++
    c = hex($29) + 256 * hex($30)
    if (n > 1 && c != (cp + 1) % 65536) gaps++
    cp = c
    t = (hex($31) + 256 * hex($32) + 65536 * hex($33) + 16777216 * hex($34)) / 1e6
    if (t >= t0 - 1e-7 && t <= t1 + 1e-7) in_span++
  }
  END { printf "%d %d %d %d\n", n, gaps + 0, bad + 0, in_span + 0 }' /tmp/fd-candump.txt >/tmp/fd-count.txt
read fd_frames fd_gaps fd_bad fd_in_span </tmp/fd-count.txt
sent=$(sed -n 's/.* \([0-9][0-9]*\) IMU samples.*/\1/p' /tmp/emu.log | tail -1)
echo "RIG-IMU-FD candump: $(wc -l </tmp/fd-candump.txt) lines, $fd_frames FD frames 110 (emulator sent ${sent:-?}), counter gaps $fd_gaps, not 48 bytes $fd_bad, $fd_in_span within imu.csv's span"
echo "---- candump (first, last)"
head -1 /tmp/fd-candump.txt
tail -1 /tmp/fd-candump.txt
[ "$fd_frames" -gt 0 ] && [ "$fd_gaps" -eq 0 ] && [ "$fd_bad" -eq 0 ] ||
  fail "candump: the FD sample stream has counter gaps or short frames" 4
[ -z "$sent" ] || [ "$fd_frames" -eq "$sent" ] || fail "candump logged $fd_frames FD frames, the emulator sent $sent" 4
[ "$fd_in_span" -eq "$rows" ] || fail "candump has $fd_in_span frames within imu.csv's span, imu.csv $rows rows" 4
exit $rc
