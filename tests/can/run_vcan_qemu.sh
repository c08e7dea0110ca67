#!/bin/bash
# Real SocketCAN on vcan0 inside qemu (issue 6). This machine's kernel has no
# AF_CAN, so: boot Debian's installed kernel (software emulation, no KVM, no
# network) with a busybox initramfs, load the CAN modules, create vcan0, mount
# the host root read-only over 9p, chroot into it and run
#   candump -n 20 vcan0        (can-utils, the independent peer)
#   VCAN_TEST                  (two raw sockets on vcan0, IMU stream, zero loss)
# vcan0 has the CAN FD MTU (72); with "--fd 1" among the test's args (the
# IMU as one CAN FD frame a sample) candump -L must also log every sample.
# then print the candump lines and "RIG-VCAN-RESULT rc=N" and power off.
#
#   run_vcan_qemu.sh PATH/TO/vcan_test [vcan_test args...]
#   run_vcan_qemu.sh --canopen-hil BIN_DIR
#   run_vcan_qemu.sh --imu-fd-hil BIN_DIR
# The second form (issue 8) runs canopen_vcan_guest.sh instead: rigd runs the
# equal-interval plan against rigsim serve's CiA 402 drives on vcan0 (IMU on
# the same bus), rigctl watches, candump must show NMT, SYNC, PDO, heartbeats.
# The third (issue 16) runs imu_fd_vcan_guest.sh: rigd reads the IMU at
# 2 kHz as CAN FD frames (proto/imu-fd.dbc) from vcan0 in real time through
# a short plan; imu.csv, rigd's counters and candump must hold every sample.
#
# Exit: the test's rc; 77 (skip) only if qemu cannot start (no qemu, no
# kernel, no modules, no busybox); 1 if the guest gave no result.
# Env: RIG_QEMU_KERNEL_VERSION (default: newest /boot/vmlinuz-* with modules),
#      RIG_QEMU_TIMEOUT (s, default 300), RIG_QEMU_KEEP=1 keeps the temp dir.
set -u

skip() {
  echo "SKIP: $*"
  exit 77
}

[ $# -ge 1 ] || {
  echo "usage: $0 PATH/TO/vcan_test [args...] | --canopen-hil BIN_DIR | --imu-fd-hil BIN_DIR" >&2
  exit 2
}
MODE=vcan
HERE=$(dirname "$(readlink -f "$0")")
if [ "$1" = "--canopen-hil" ] || [ "$1" = "--imu-fd-hil" ]; then
  MODE=${1#--}
  GUEST_SCRIPT=$HERE/canopen_vcan_guest.sh
  [ "$MODE" = imu-fd-hil ] && GUEST_SCRIPT=$HERE/imu_fd_vcan_guest.sh
  BIN_DIR=$(readlink -f "${2:-}")
  set -- "$BIN_DIR/rigsim"
  for b in rigsim rigd rigctl; do
    [ -x "$BIN_DIR/$b" ] || { echo "FAIL: $BIN_DIR/$b not found or not executable"; exit 1; }
  done
fi
TEST_BIN=$(readlink -f "$1")
shift
TEST_ARGS="$*"
[ -x "$TEST_BIN" ] || {
  echo "FAIL: test program $TEST_BIN not found or not executable"
  exit 1
}

QEMU=$(command -v qemu-system-x86_64) || skip "qemu-system-x86_64 not installed (apt-get install qemu-system-x86)"
BUSYBOX=""
for b in /bin/busybox /usr/bin/busybox; do
  if [ -x "$b" ] && file -L "$b" 2>/dev/null | grep -q 'statically linked'; then BUSYBOX=$b; break; fi
done
[ -n "$BUSYBOX" ] || skip "no static busybox (apt-get install busybox-static)"
command -v cpio >/dev/null || skip "cpio not installed"
command -v candump >/dev/null || skip "candump not installed (apt-get install can-utils)"

# The kernel: the newest /boot/vmlinuz-VER that has /lib/modules/VER.
KVER=${RIG_QEMU_KERNEL_VERSION:-}
if [ -z "$KVER" ]; then
  for k in $(printf '%s\n' /boot/vmlinuz-* | sort -V -r); do
    v=${k#/boot/vmlinuz-}
    if [ -d "/lib/modules/$v/kernel" ]; then KVER=$v; break; fi
  done
fi
[ -n "$KVER" ] || skip "no /boot/vmlinuz-* with matching /lib/modules (apt-get install linux-image-amd64)"
KERNEL=/boot/vmlinuz-$KVER
MODDIR=/lib/modules/$KVER
[ -r "$KERNEL" ] || skip "kernel $KERNEL not readable"
[ -d "$MODDIR/kernel" ] || skip "no modules in $MODDIR"

WORK=$(mktemp -d /tmp/rig-vcan-qemu.XXXXXX)
cleanup() {
  if [ "${RIG_QEMU_KEEP:-0}" = 1 ]; then echo "kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
ROOT=$WORK/initramfs
mkdir -p "$ROOT"/{bin,sbin,proc,sys,dev,tmp,host,modules}
cp "$BUSYBOX" "$ROOT/bin/busybox"
for a in sh mount umount insmod mkdir cat echo sleep ip chroot poweroff grep ls mknod; do
  ln -s busybox "$ROOT/bin/$a"
done

# Modules in load order; a missing one may be built in (or not exist in this version).
MODULES="virtio_ring virtio virtio_pci_modern_dev virtio_pci_legacy_dev virtio_pci netfs fscache
9pnet 9pnet_virtio 9p can can-raw can-dev vcan"
: >"$ROOT/modules/order"
for m in $MODULES; do
  f=$(find "$MODDIR/kernel" \( -name "$m.ko" -o -name "$m.ko.xz" -o -name "$m.ko.zst" -o -name "$m.ko.gz" \) 2>/dev/null | head -1)
  if [ -z "$f" ]; then
    echo "note: module $m not in $MODDIR (built in or absent in $KVER), skipped"
    continue
  fi
  out=$ROOT/modules/$m.ko
  case "$f" in
    *.ko.xz) xz -dc "$f" >"$out" || skip "cannot decompress $f" ;;
    *.ko.zst) zstd -qdc "$f" >"$out" || skip "cannot decompress $f (zstd)" ;;
    *.ko.gz) gzip -dc "$f" >"$out" || skip "cannot decompress $f" ;;
    *) cp "$f" "$out" ;;
  esac
  echo "$m" >>"$ROOT/modules/order"
done

# vcan_test --fd 1 (rig-imu-canfd/1, one FD frame 0x110 a sample, no health
# frames): candump -L must log every sample as an FD line "110##...".
FD_SAMPLES=""
case " $TEST_ARGS " in
  *" --fd 1 "*)
    FD_SAMPLES=$(echo "$TEST_ARGS" | sed -n 's/.*--samples \([0-9]*\).*/\1/p')
    FD_SAMPLES=${FD_SAMPLES:-5000}
    ;;
esac

# What the guest runs inside the host root (host's /bin/sh, candump, ip).
cat >"$ROOT/guest-test.sh" <<EOF
#!/bin/sh
cd /tmp
FD_SAMPLES="$FD_SAMPLES"
timeout 30 candump -n 20 vcan0 >/tmp/candump.txt 2>&1 &
dump=\$!
if [ -n "\$FD_SAMPLES" ]; then
  timeout 60 candump -L -d -r 8388608 -n \$FD_SAMPLES vcan0,110:7FF >/tmp/candump-fd.log 2>&1 &
else
  timeout 30 candump -n 2 vcan0,104:7FF >/tmp/candump-health.txt 2>&1 &
fi
dump_h=\$!
sleep 1
/tmp/rig-test-bin $TEST_ARGS
rc=\$?
wait \$dump; wait \$dump_h
echo "---- candump -n 20 vcan0"
cat /tmp/candump.txt
if [ -n "\$FD_SAMPLES" ]; then
  fd_lines=\$(grep -c ' vcan0 110##' /tmp/candump-fd.log)
  echo "---- candump -L vcan0,110:7FF (CAN FD samples): \$fd_lines FD lines of \$FD_SAMPLES sent; first and last:"
  head -2 /tmp/candump-fd.log; tail -1 /tmp/candump-fd.log
  if [ "\$fd_lines" -ne "\$FD_SAMPLES" ]; then
    echo "candump did not log every CAN FD sample"
    [ \$rc -eq 0 ] && rc=4
  fi
else
  echo "---- candump -n 2 vcan0,104:7FF (health frames)"
  cat /tmp/candump-health.txt
fi
echo "----"
if [ "\$(grep -c 'vcan0' /tmp/candump.txt)" -ne 20 ]; then
  echo "candump did not see 20 frames"
  [ \$rc -eq 0 ] && rc=3
fi
exit \$rc
EOF
chmod +x "$ROOT/guest-test.sh"
if [ "$MODE" != vcan ]; then
  cp "$GUEST_SCRIPT" "$ROOT/guest-test.sh"
  mkdir -p "$ROOT/rig-bin"
  cp "$BIN_DIR/rigsim" "$BIN_DIR/rigd" "$BIN_DIR/rigctl" "$HERE/guest_rig.sh" "$ROOT/rig-bin/" ||
    skip "cannot copy rig binaries"
fi
# The CAN FD layout's DBC and map travel with the binaries (a checkout in
# /tmp is hidden by the guest's tmpfs).
if [ "$MODE" = imu-fd-hil ]; then
  cp "$HERE/../../proto/imu-fd.dbc" "$HERE/../../proto/imu-fd-map.toml" "$ROOT/rig-bin/" ||
    skip "cannot copy proto/imu-fd.dbc and imu-fd-map.toml"
fi
# The test program travels in the initramfs: the guest mounts a tmpfs over
# the host's /tmp, where a checkout (and so the binary) may live.
cp "$TEST_BIN" "$ROOT/rig-test-bin" || skip "cannot copy $TEST_BIN into the initramfs"

cat >"$ROOT/init" <<'EOF'
#!/bin/sh
export PATH=/bin:/sbin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
echo "RIG-INIT start $(cat /proc/sys/kernel/osrelease)"
for m in $(cat /modules/order); do
  insmod /modules/$m.ko 2>/tmp/insmod.err || {
    if grep -q 'File exists' /tmp/insmod.err; then :; else echo "insmod $m: $(cat /tmp/insmod.err)"; fi
  }
done
result() {
  echo "RIG-VCAN-RESULT rc=$1"
  poweroff -f
  sleep 5
}
mount -t 9p -o trans=virtio,version=9p2000.L,ro host /host || { echo "cannot mount the host root over 9p"; result 90; }
mount -t proc proc /host/proc && mount -t sysfs sys /host/sys && mount -t devtmpfs dev /host/dev &&
  mount -t tmpfs tmp /host/tmp || { echo "cannot mount proc/sys/dev/tmp in the host root"; result 91; }
cp /guest-test.sh /host/tmp/guest-test.sh 2>/dev/null || cat /guest-test.sh >/host/tmp/guest-test.sh
cat /rig-test-bin >/host/tmp/rig-test-bin && chmod +x /host/tmp/rig-test-bin || { echo "cannot copy the test program"; result 93; }
if [ -d /rig-bin ]; then
  mkdir -p /host/tmp/rig-bin
  for f in /rig-bin/*; do
    cat "$f" >"/host/tmp/rig-bin/${f##*/}" && chmod +x "/host/tmp/rig-bin/${f##*/}" || result 93
  done
fi
echo "RIG-INIT modules loaded; creating vcan0"
# The host's iproute2 first (busybox ip may lack "type vcan").
if chroot /host /bin/ip link add dev vcan0 type vcan; then
  echo "vcan0 added (iproute2)"
elif ip link add dev vcan0 type vcan; then
  echo "vcan0 added (busybox ip)"
else
  echo "cannot create vcan0"
  result 92
fi
# CAN FD MTU (72): FD frames and classic ones both pass.
chroot /host /bin/ip link set vcan0 mtu 72 || ip link set vcan0 mtu 72 || { echo "cannot set vcan0 mtu 72 (CAN FD)"; result 92; }
chroot /host /bin/ip link set up vcan0 || ip link set up vcan0 || { echo "cannot set vcan0 up"; result 92; }
chroot /host /bin/ip -details link show vcan0
# A guest vCPU held back by the host must not cost frames: the receive
# backlog (netdev_max_backlog, 1000 frames = 0.5 s at 2 kHz) made deep.
echo 100000 >/proc/sys/net/core/netdev_max_backlog || echo "cannot raise netdev_max_backlog"
# rmem_max stays at the kernel's default (208 KiB, ~0.1 s of FD frames at
# 2 kHz): rigd forces its 4 MiB CAN receive buffer (SO_RCVBUFFORCE, root
# here; drivers/src/can_socketcan.cpp) and would warn otherwise, which
# --imu-fd-hil checks. With SO_RCVBUF alone, a starved guest's catch-up
# burst cost rigd 2649 samples while candump -r lost none.
echo "net.core.rmem_max $(cat /proc/sys/net/core/rmem_max)"
# Loopback, for a turntable emulated over TCP in the guest (--imu-fd-hil).
chroot /host /bin/ip link set up lo || ip link set up lo || { echo "cannot set lo up"; result 92; }
chroot /host /bin/sh /tmp/guest-test.sh
result $?
EOF
chmod +x "$ROOT/init"

(cd "$ROOT" && find . | cpio -o -H newc --quiet >"$WORK/initramfs.cpio") || skip "cannot build the initramfs"

echo "qemu: kernel $KERNEL, test $TEST_BIN $TEST_ARGS (software emulation, no network)"
LOG=$WORK/console.log
SMP=1
[ "$MODE" != vcan ] && SMP=${RIG_QEMU_SMP:-2}  # rigsim, rigd, candump at once
start=$(date +%s)
timeout "${RIG_QEMU_TIMEOUT:-300}" "$QEMU" \
  -machine pc -accel tcg -m 1024 -smp "$SMP" -nographic -no-reboot -nic none \
  -monitor none -serial stdio \
  -kernel "$KERNEL" -initrd "$WORK/initramfs.cpio" \
  -append "console=ttyS0 quiet panic=-1" \
  -virtfs local,path=/,mount_tag=host,security_model=none,readonly=on,multidevs=remap \
  </dev/null >"$LOG" 2>"$WORK/qemu.err"
qrc=$?
elapsed=$(($(date +%s) - start))
tr -d '\r' <"$LOG" >"$LOG.txt"
cat "$LOG.txt"
if ! grep -q 'RIG-INIT start' "$LOG.txt"; then
  echo "qemu exited with $qrc after ${elapsed}s; stderr:"
  cat "$WORK/qemu.err"
  [ $qrc -eq 124 ] && {
    echo "FAIL: guest did not reach /init within the timeout"
    exit 1
  }
  skip "qemu could not start the guest (exit $qrc)"
fi
rc=$(sed -n 's/.*RIG-VCAN-RESULT rc=\([0-9]*\).*/\1/p' "$LOG.txt" | tail -1)
if [ -z "$rc" ]; then
  echo "FAIL: no RIG-VCAN-RESULT from the guest (qemu exit $qrc after ${elapsed}s)"
  cat "$WORK/qemu.err"
  exit 1
fi
echo "qemu run: ${elapsed}s, guest result rc=$rc"
exit "$rc"
