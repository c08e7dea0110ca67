#!/bin/sh
# Runs inside the qemu guest of run_vcan_qemu.sh --canopen-hil (chrooted in
# the host root, vcan0 up): the equal-interval plan by rigd against rigsim
# serve's three CiA 402 drives on SocketCAN vcan0, the IMU on the same bus,
# rigctl start --watch, with candump capturing the bus. Checks that the run
# completed and that the capture holds NMT, SYNC, PDO and heartbeat traffic.
# Binaries in /tmp/rig-bin (rigsim, rigd, rigctl). Exit 0 = all good.
cd /tmp || exit 90
B=/tmp/rig-bin
BUS=socketcan:vcan0
# Software emulation is slow: a modest time scale, a 50 Hz IMU, 10 deg/s
# rotations, 10 s windows, and a 2 s heartbeat timeout (a starved guest
# thread must not look like a lost drive).
TT="canopen:$BUS:outer=1,middle=2,inner=3,hb_timeout_ms=2000"
SCALE=${RIG_CANOPEN_TIME_SCALE:-8}

timeout 900 candump -t z vcan0 >/tmp/co-candump.txt 2>&1 &
dump=$!
sleep 0.5
$B/rigsim serve --scenario paper --turntable "$TT" --imu "$BUS" --time-scale "$SCALE" \
  --imu-rate 50 --truth-out /tmp/truth.json >/tmp/emu.log 2>&1 &
emu=$!
cat >/tmp/rigd.toml <<EOT
[rig]
turntable = "$TT"
imu = "$BUS"
gpio = "emulated"
imu_rate_hz = 50
table_poll_s = 0.01
preflight_s = 2
[site]
latitude_deg = 45.0
gravity_mps2 = 9.8
earth_rate_dph = 15.04107
[plan]
align_s = 10
dwell_s = 10
rate_dps = 10
accel_dps2 = 10
move_rate_dps = 10
[storage]
dir = "/tmp/runs"
[control]
unix = "/tmp/rigd.sock"
EOT
$B/rigd --config /tmp/rigd.toml >/tmp/rigd.log 2>&1 &
rigd=$!
i=0
while [ $i -lt 300 ]; do
  $B/rigctl --socket /tmp/rigd.sock status 2>/dev/null | grep -q "rig ready" && break
  sleep 0.2
  i=$((i + 1))
done
start=$(date +%s)
timeout 700 $B/rigctl --socket /tmp/rigd.sock start --watch >/tmp/watch.txt 2>&1
rc=$?
echo "RIG-CANOPEN plan: rigctl rc=$rc after $(($(date +%s) - start)) s"
sleep 1
kill $rigd 2>/dev/null
wait $rigd
kill $emu 2>/dev/null
wait $emu
sleep 0.3
kill $dump 2>/dev/null
wait $dump

echo "---- rigctl watch (tail)"
tr '\r' '\n' </tmp/watch.txt | tail -3
echo "---- rigd log (head, tail)"
head -5 /tmp/rigd.log
tail -6 /tmp/rigd.log
echo "---- emulator log"
cat /tmp/emu.log
if [ $rc -eq 0 ] && ! grep -q "completed" /tmp/watch.txt; then
  echo "rigctl exited 0 without \"completed\""
  rc=5
fi

# Traffic classes in the capture: " (000.001234)  vcan0  080   [0] "
count() { grep -cE "vcan0 +$1 +\[" /tmp/co-candump.txt; }
nmt=$(count '000')
sync=$(count '080')
tpdo=$(count '(18|28)[123]')
rpdo=$(count '(20|30)[123]')
hb_drives=$(count '70[123]')
hb_master=$(count '77F')
sdo=$(count '(58|60)[123]')
imu=$(count '10[0-4]')
echo "RIG-CANOPEN candump: $(wc -l </tmp/co-candump.txt) frames: NMT $nmt, SYNC $sync, TPDO $tpdo, RPDO $rpdo, heartbeat drives $hb_drives master $hb_master, SDO $sdo, IMU $imu"
echo "---- candump examples"
for id in 000 080 181 281 201 701 77F 601 581 100; do
  grep -m1 -E "vcan0 +$id +\[" /tmp/co-candump.txt
done
echo "----"
for c in "NMT:$nmt" "SYNC:$sync" "TPDO:$tpdo" "RPDO:$rpdo" "heartbeat-drives:$hb_drives" \
  "heartbeat-master:$hb_master" "SDO:$sdo" "IMU:$imu"; do
  if [ "${c#*:}" -eq 0 ]; then
    echo "candump saw no ${c%%:*} frames"
    [ $rc -eq 0 ] && rc=4
  fi
done
# NMT reset communication (0x82) and start (0x01) for each node.
for n in 01 02 03; do
  grep -qE "vcan0 +000 +\[2\] +82 $n" /tmp/co-candump.txt || { echo "no NMT reset of node $n"; [ $rc -eq 0 ] && rc=4; }
  grep -qE "vcan0 +000 +\[2\] +01 $n" /tmp/co-candump.txt || { echo "no NMT start of node $n"; [ $rc -eq 0 ] && rc=4; }
done
exit $rc
