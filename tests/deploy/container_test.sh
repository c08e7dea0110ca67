#!/usr/bin/env bash
# What a lab operator does (issue 18), under a real systemd in a booted
# Debian 12 container:
#   the Debian package built from this tree (cpack), a bookworm root
#   (debootstrap --variant=minbase, cached under WORK after the first run),
#   systemd booted in it (systemd-nspawn -b --keep-unit --register=no;
#   commands through nsenter), `apt install ./rigd_*.deb`, rigsim and rigd
#   as services, a short plan with rigctl as an operator in group rigd,
#   aborted mid-run and `systemctl stop` mid-run, the journal's priorities
#   and STATUS, SIGSTOP for the watchdog restart, a configuration typo that
#   must stop the service without a restart loop.
# Everything it starts is stopped on success and on failure (trap). Exits
# 77 (skipped) only when not root or when systemd-nspawn cannot boot here.
#   container_test.sh BUILD_DIR WORK_DIR
# RIG_DEBIAN_MIRROR overrides the mirror (default: the host's apt source).
set -uo pipefail
BUILD=$(realpath "$1")
WORK=$2
mkdir -p "$WORK" && WORK=$(realpath "$WORK")
BASE=$WORK/bookworm-base # cached debootstrap result
ROOT=$WORK/root          # this run's copy
PKG=$WORK/pkg
LOG=$WORK/test.log
T0=$(date +%s)
NSPAWN= LEADER=

say() { printf '[%4ds] %s\n' $(($(date +%s) - T0)) "$*" | tee -a "$LOG"; }
skip() { say "SKIP: $*"; exit 77; }
fail() {
  say "FAIL: $*"
  if [ -n "$LEADER" ]; then
    ct journalctl --no-pager -u rigd -u rigsim -n 60
  fi
  exit 1
}
# ct CMD...: runs CMD in the container, echoing the command and its output.
ct() {
  printf '# %s\n' "$*" >>"$LOG"
  local out rc
  out=$(timeout 240 nsenter -t "$LEADER" -a -- env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@" 2>&1)
  rc=$?
  printf '%s\n' "$out" | tee -a "$LOG"
  return $rc
}
# q CMD...: the same, quietly (for polling); prints the output only.
q() {
  nsenter -t "$LEADER" -a -- env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 "$@" 2>&1
}
prop() { q systemctl show -p "$2" --value "$1"; }
# wait_for SECONDS DESCRIPTION CMD...: polls CMD until it succeeds.
wait_for() {
  local end=$(($(date +%s) + $1)) what=$2
  shift 2
  until "$@" >/dev/null 2>&1; do
    [ "$(date +%s)" -lt $end ] || return 1
    sleep 1
  done
  say "ok: $what"
}

cleanup() {
  local rc=$?
  if [ -n "$NSPAWN" ] && kill -0 "$NSPAWN" 2>/dev/null; then
    # systemctl poweroff, else SIGTERM (nspawn asks the container's systemd to
    # power off), else SIGKILL to the container's PID 1 (its whole PID namespace).
    [ -n "$LEADER" ] && q systemctl poweroff --no-block >/dev/null 2>&1
    for i in $(seq 30); do
      kill -0 "$NSPAWN" 2>/dev/null || break
      [ "$i" = 15 ] && kill -TERM "$NSPAWN" 2>/dev/null
      sleep 1
    done
    kill -0 "$NSPAWN" 2>/dev/null || say "container powered off"
    if kill -0 "$NSPAWN" 2>/dev/null; then
      say "container did not power off in 30 s: killing it"
      [ -n "$LEADER" ] && kill -KILL "$LEADER" 2>/dev/null
      kill -KILL "$NSPAWN" 2>/dev/null
    fi
    wait "$NSPAWN" 2>/dev/null
  fi
  rm -rf "$ROOT"
  say "done (exit $rc); log: $LOG"
  exit $rc
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

: >"$LOG"
[ "$(id -u)" -eq 0 ] || skip "not root (systemd-nspawn needs root)"
command -v systemd-nspawn >/dev/null || skip "systemd-nspawn not installed (apt-get install systemd-container)"
command -v debootstrap >/dev/null || fail "debootstrap not installed (./setup.sh installs it)"

# 1. The package, from this build tree.
rm -rf "$PKG" && mkdir -p "$PKG"
say "cpack -G DEB --config $BUILD/CPackConfig.cmake -B $PKG"
cpack -G DEB --config "$BUILD/CPackConfig.cmake" -B "$PKG" >"$WORK/cpack.log" 2>&1 ||
  { cat "$WORK/cpack.log"; fail "cpack"; }
DEB=$(ls "$PKG"/rigd_*.deb 2>/dev/null | head -1)
[ -n "$DEB" ] || fail "no rigd_*.deb in $PKG"
say "package: $(basename "$DEB")"
dpkg-deb -I "$DEB" | grep -E '^ (Package|Version|Architecture|Depends):' | tee -a "$LOG"

# 2. A Debian 12 root (once; then copied).
if [ ! -d "$BASE" ]; then
  MIRROR=${RIG_DEBIAN_MIRROR:-$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.sources \
    /etc/apt/sources.list.d/*.list 2>/dev/null |
    sed -n -e 's|^URIs: *\([^ ]*/debian\)/*$|\1|p' -e 's|^deb  *\(http[^ ]*/debian\)/* .*|\1|p' |
    head -1)}
  MIRROR=${MIRROR:-http://deb.debian.org/debian}
  say "debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus bookworm (mirror $MIRROR)"
  rm -rf "$BASE.tmp"
  start=$(date +%s)
  debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus bookworm "$BASE.tmp" \
    "$MIRROR" >"$WORK/debootstrap.log" 2>&1 || { tail -20 "$WORK/debootstrap.log"; fail "debootstrap"; }
  mv "$BASE.tmp" "$BASE"
  say "debootstrap took $(($(date +%s) - start)) s"
fi
rm -rf "$ROOT"
cp -a "$BASE" "$ROOT" || fail "copy of $BASE"

# 3. Boot systemd in it.
say "systemd-nspawn -b -D $ROOT --keep-unit --register=no --bind-ro=$PKG:/pkg"
systemd-nspawn -q -b -D "$ROOT" --keep-unit --register=no -M rigd-deploy-test \
  --bind-ro="$PKG:/pkg" </dev/null >"$WORK/console.log" 2>&1 &
NSPAWN=$!
for _ in $(seq 20); do
  LEADER=$(pgrep -P "$NSPAWN" | head -1)
  [ -n "$LEADER" ] && break
  kill -0 "$NSPAWN" 2>/dev/null || break
  sleep 0.5
done
if [ -z "$LEADER" ]; then
  cat "$WORK/console.log"
  skip "systemd-nspawn cannot boot a container here (console above)"
fi
# "offline" until the container's systemd listens; then --wait waits for the boot.
# The container's init: nspawn's child that runs systemd (nspawn may fork
# an intermediate child first, which exits; look again on every try).
container_init() {
  local p
  for p in $(pgrep -P "$NSPAWN"); do
    [ "$(cat /proc/"$p"/comm 2>/dev/null)" = systemd ] && { echo "$p"; return; }
  done
  pgrep -P "$NSPAWN" | head -1
}
for _ in $(seq 120); do
  LEADER=$(container_init)
  state=$(timeout 120 nsenter -t "$LEADER" -a -- systemctl is-system-running --wait 2>&1)
  case $state in running | degraded) break ;; esac
  kill -0 "$NSPAWN" 2>/dev/null || break
  sleep 1
done
say "container booted (leader pid $LEADER): $state"
case $state in running | degraded) ;; *) cat "$WORK/console.log"; skip "systemd did not boot in the container: $state" ;; esac

# 4. Install the package as an operator would.
ct apt-get update -q >/dev/null || fail "apt-get update in the container"
say "apt-get install -y ./$(basename "$DEB")"
ct apt-get install -y -q --no-install-recommends "/pkg/$(basename "$DEB")" | tail -3 ||
  fail "apt install of the package"
ct dpkg-query -W -f='${Conffiles}\n' rigd
ct getent passwd rigd || fail "sysusers did not create the user rigd"
ct stat -c '%A %U:%G %n' /var/lib/rigd /var/lib/rigd/runs /etc/rigd/rigd.toml
[ "$(q stat -c %a:%U /var/lib/rigd/runs)" = "750:rigd" ] || fail "/var/lib/rigd/runs is not 0750 rigd"
ct systemd-analyze verify /lib/systemd/system/rigd.service /lib/systemd/system/rigsim.service ||
  fail "systemd-analyze verify"
ct systemd-analyze security rigd.service rigsim.service --no-pager | grep -E "Overall|^→"

# 5. Configure: the emulator as a service (faster than real time), short
# windows, then start both; an operator in group rigd.
ct mkdir -p /etc/systemd/system/rigsim.service.d
q sh -c 'printf "[Service]\nExecStart=\nExecStart=/usr/bin/rigsim serve --modbus modbus-tcp:127.0.0.1:1502 --imu socketcand:127.0.0.1:29536:can0 --time-scale 20 --imu-rate 100\n" >/etc/systemd/system/rigsim.service.d/time-scale.conf'
ct sed -i -e 's/^imu_rate_hz = .*/imu_rate_hz = 100/' -e 's/^align_s = .*/align_s = 20/' \
  -e 's/^dwell_s = .*/dwell_s = 20/' -e 's/^move_rate_dps = .*/move_rate_dps = 10/' \
  -e 's/^preflight_s = .*/preflight_s = 1/' /etc/rigd/rigd.toml
ct rigd --config /etc/rigd/rigd.toml --check || fail "the edited configuration does not check"
ct useradd -m -G rigd op
ct useradd -m outsider
ct systemctl daemon-reload
say "systemctl enable --now rigsim rigd"
ct systemctl enable --now rigsim.service rigd.service || fail "systemctl enable --now rigsim rigd"
ct systemctl status rigd --no-pager -n 0 | head -12
say "STATUS: $(prop rigd StatusText)"
# rigd is READY at once (the control socket answers); the rig a moment later.
ready() { prop rigd StatusText | grep -q "^idle"; }
wait_for 30 "STATUS idle: the rig answers" ready || fail "rigd does not get ready with rigsim running"
ct runuser -u op -- rigctl status || fail "rigctl status as op (group rigd)"
outsider=$(q runuser -u outsider -- rigctl status) && fail "rigctl status as a user outside group rigd succeeded"
printf '# runuser -u outsider -- rigctl status\n%s\n' "$outsider" | tee -a "$LOG"
printf '%s\n' "$outsider" | grep -q "add yourself to group rigd (sudo usermod -aG rigd" ||
  fail "rigctl does not tell a user outside group rigd to join it"

# 6. A short plan as op, aborted mid-run.
ct runuser -u op -- rigctl start --label deploy-test || fail "rigctl start as op"
running() { q runuser -u op -- rigctl status | grep -qE "step ([2-9]|1[0-9])/"; }
wait_for 120 "run 1 reached step 2" running || { ct runuser -u op -- rigctl status; fail "run 1 does not progress"; }
say "STATUS while running: $(prop rigd StatusText)"
ct runuser -u op -- rigctl abort --reason "deploy test: stop mid-run" || fail "rigctl abort"
idle() { ! q runuser -u op -- rigctl status | grep -qE "step [0-9]+/"; }
wait_for 30 "run 1 ended" idle || fail "run 1 did not end after abort"
ct runuser -u op -- rigctl status
ct runuser -u op -- rigctl runs
# Group rigd reads the run, only rigd writes it: directories 0750, files 0640.
ct sh -c 'find /var/lib/rigd/runs -mindepth 1 -maxdepth 2 -printf "%m %u:%g %P\n" | sort | uniq -c -w 4 | head'
odd=$(q find /var/lib/rigd/runs \( -type d ! -perm 750 \) -o \( -type f ! -perm 640 \))
[ -z "$odd" ] || fail "files of the run without modes 0750/0640: $odd"

# 7. The journal's priorities.
warnings=$(q journalctl -u rigd -p warning --no-pager -o cat)
printf '# journalctl -u rigd -p warning -o cat\n%s\n' "$warnings" | tee -a "$LOG"
printf '%s\n' "$warnings" | grep -q "aborted" || fail "journalctl -p warning does not show the abort"
ct sh -c 'journalctl -u rigd -o json --no-pager | grep -o "\"PRIORITY\":\"[0-9]\"" | sort | uniq -c'
infos=$(q journalctl -u rigd -p info..info -o cat --no-pager)
printf '%s\n' "$infos" | grep -q "starting with" || fail "rigd's start line is not at PRIORITY=6"
if q journalctl -u rigd -o cat --no-pager | grep -E '^<[0-9a-z]+>'; then
  fail "journal messages still carry a <priority> prefix as text"
fi
[ -n "$(q journalctl -t rigd -n 1 -o cat --no-pager)" ] || fail "no SYSLOG_IDENTIFIER=rigd"
say "ok: priorities: warning lines at -p warning, info at 6, no <...> text"
# The run's lines carry RUN_ID= and STEP= (journald's native protocol).
run1=$(q sh -c 'ls /var/lib/rigd/runs | head -1')
ct sh -c "journalctl -u rigd -o verbose --no-pager RUN_ID=$run1 | grep -E '^ +(RUN_ID|STEP|PRIORITY|MESSAGE)=' | tail -8"
run_lines=$(q journalctl -u rigd -o verbose --no-pager RUN_ID="$run1")
printf '%s\n' "$run_lines" | grep -q "MESSAGE=run $run1: aborted" ||
  fail "journalctl RUN_ID=$run1 does not show the run's abort"
printf '%s\n' "$run_lines" | grep -qE '^ +STEP=[0-9]+$' || fail "the run's journal lines have no STEP="
say "ok: journalctl RUN_ID=$run1 shows the run's lines, with STEP="

# 8. systemctl stop mid-run: rigd stops cleanly within TimeoutStopSec.
ct runuser -u op -- rigctl start --label deploy-test-stop || fail "rigctl start (run 2)"
wait_for 120 "run 2 reached step 2" running || fail "run 2 does not progress"
say "systemctl stop rigd (mid-run)"
ct timeout 40 systemctl stop rigd.service || fail "systemctl stop rigd mid-run"
ct systemctl show rigd -p ActiveState -p Result -p ExecMainStatus
[ "$(prop rigd Result)" = success ] || fail "rigd did not stop cleanly mid-run"
ct sh -c 'ls -l /var/lib/rigd/runs | tail -3'
ct systemctl start rigd.service || fail "systemctl start rigd after the stop"
ct runuser -u op -- rigctl status

# 9. SIGSTOP: the watchdog restarts rigd.
pid=$(prop rigd MainPID)
restarts=$(prop rigd NRestarts)
say "kill -STOP $pid (rigd's main process; WatchdogSec=$(prop rigd WatchdogUSec))"
ct sh -c "kill -STOP $pid"
restarted() { p=$(prop rigd MainPID); [ "$p" != "$pid" ] && [ "$p" != 0 ] &&
  [ "$(prop rigd ActiveState)" = active ] && [ "$(prop rigd NRestarts)" -gt "$restarts" ]; }
wait_for 90 "the watchdog restarted rigd" restarted || { ct systemctl status rigd --no-pager; fail "no watchdog restart"; }
ct sh -c 'journalctl -u rigd --no-pager -o cat | grep -i -m2 watchdog'
ct systemctl show rigd -p MainPID -p NRestarts -p StatusText

# 10. The rig off: rigd starts anyway (active, READY) and says what it waits
# for; once the emulator answers it is ready. The status after the restart
# names the last run (run 2, stopped mid-run).
say "systemctl stop rigsim; systemctl restart rigd (the rig off)"
ct systemctl stop rigsim.service
ct timeout 20 systemctl restart rigd.service || fail "rigd does not start with the rig off"
ct systemctl show rigd -p ActiveState -p SubState -p StatusText
[ "$(prop rigd ActiveState)" = active ] || fail "rigd is not active with the rig off"
waiting() { prop rigd StatusText | grep -q "^waiting for the rig: turntable not answering"; }
wait_for 10 "STATUS waiting for the rig" waiting || fail "STATUS does not say what rigd waits for"
ct runuser -u op -- rigctl status
q runuser -u op -- rigctl status | grep -q "last run .*recorded before rigd started" ||
  fail "rigctl status after the restart does not name the last run"
ct systemctl start rigsim.service
wait_for 30 "STATUS idle once the emulator answers" ready || fail "rigd not ready after rigsim started"
say "STATUS: $(prop rigd StatusText)"
ct sh -c 'journalctl -u rigd -o cat --no-pager -n 40 | grep -E "rig (not )?ready"'

# 11. A configuration typo stops the service: failed, exit 2, no loop
# (systemctl restart resets NRestarts: any automatic restart counts).
ct sed -i 's/^dwell_s = /dwel_s = /' /etc/rigd/rigd.toml
say "systemctl restart rigd (with dwel_s)"
ct timeout 60 systemctl restart rigd.service && fail "systemctl restart with a typo succeeded"
sleep 10 # five RestartSec= periods: a loop would show here
ct systemctl show rigd -p ActiveState -p Result -p ExecMainStatus -p NRestarts
[ "$(prop rigd ActiveState)" = failed ] || fail "rigd is not failed after the typo"
[ "$(prop rigd ExecMainStatus)" = 2 ] || fail "rigd did not exit 2 on the typo"
[ "$(prop rigd NRestarts)" = 0 ] || fail "rigd was restarted after the typo (loop)"
errs=$(q journalctl -u rigd -p err --no-pager -o cat)
printf '# journalctl -u rigd -p err -o cat\n%s\n' "$errs" | tee -a "$LOG"
[ "$(printf '%s\n' "$errs" | grep -c dwel_s)" = 1 ] ||
  fail "the typo's message is not in the journal at priority err exactly once"
ct sed -i 's/^dwel_s = /dwell_s = /' /etc/rigd/rigd.toml
# This test started rigd five times within a minute: StartLimitBurst=5.
ct systemctl reset-failed rigd.service
ct systemctl restart rigd.service || fail "rigd does not start again after the fix"
ct systemctl is-active rigd.service rigsim.service || fail "services not active at the end"

say "PASS: package installed and run in a booted Debian 12 ($(($(date +%s) - T0)) s)"
