#!/bin/sh
# Runs inside the qemu guest of run_vcan_qemu.sh --canopen-hil (chrooted in
# the host root, vcan0 up): the equal-interval plan by rigd against rigsim
# serve's three CiA 402 drives on SocketCAN vcan0, the IMU on the same bus,
# rigctl start --watch, with candump capturing the bus. Checks that the run
# completed and that the capture holds NMT, SYNC, PDO and heartbeat traffic.
# Binaries in /tmp/rig-bin (rigsim, rigd, rigctl). Exit 0 = all good.
cd /tmp || exit 90
. /tmp/rig-bin/guest_rig.sh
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
[plan]
align_s = 10
dwell_s = 10
rate_dps = 10
accel_dps2 = 10
move_rate_dps = 10
EOT
rigd_common_sections >>/tmp/rigd.toml
start_rigd
run_plan RIG-CANOPEN 700
sleep 1
stop_rig

report_run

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
