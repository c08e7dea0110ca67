# What the rigd guest scripts of run_vcan_qemu.sh share (sourced, POSIX sh;
# binaries in /tmp/rig-bin): rigd's config sections common to them, rigd
# started and waited for, the plan run by rigctl start --watch, the report.
B=/tmp/rig-bin

# The [site], [storage] and [control] sections (append to /tmp/rigd.toml).
rigd_common_sections() {
  cat <<EOT
[site]
latitude_deg = 45.0
gravity_mps2 = 9.8
earth_rate_dph = 15.04107
[storage]
dir = "/tmp/runs"
[control]
unix = "/tmp/rigd.sock"
EOT
}

# rigd on /tmp/rigd.toml (log /tmp/rigd.log), waited for until it reports
# the rig ready (60 s at most); its pid in $rigd.
start_rigd() {
  $B/rigd --config /tmp/rigd.toml >/tmp/rigd.log 2>&1 &
  rigd=$!
  i=0
  while [ $i -lt 300 ]; do
    $B/rigctl --socket /tmp/rigd.sock status 2>/dev/null | grep -q "rig ready" && break
    sleep 0.2
    i=$((i + 1))
  done
}

# run_plan TAG LIMIT_S: rigctl start --watch into /tmp/watch.txt; its exit
# status in $rc.
run_plan() {
  start=$(date +%s)
  timeout "$2" $B/rigctl --socket /tmp/rigd.sock start --watch >/tmp/watch.txt 2>&1
  rc=$?
  echo "$1 plan: rigctl rc=$rc after $(($(date +%s) - start)) s"
}

# The watch's end, rigd's log and the emulator's; rc 5 when rigctl exited
# 0 without "completed".
report_run() {
  echo "---- rigctl watch (tail)"
  tr '\r' '\n' </tmp/watch.txt | tail -3
  echo "---- rigd log (head, tail)"
  head -5 /tmp/rigd.log
  tail -8 /tmp/rigd.log
  echo "---- emulator log"
  cat /tmp/emu.log
  if [ $rc -eq 0 ] && ! grep -q "completed" /tmp/watch.txt; then
    echo "rigctl exited 0 without \"completed\""
    rc=5
  fi
}

# rigd ($rigd), then the emulator ($emu), then the capture ($dump) stopped.
stop_rig() {
  kill $rigd 2>/dev/null
  wait $rigd
  kill $emu 2>/dev/null
  wait $emu
  sleep 0.3
  kill $dump 2>/dev/null
  wait $dump
}
