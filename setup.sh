#!/usr/bin/env bash
# rigd setup: installs every Debian 12 package the project needs, then
# optionally builds and runs something.
#
#   ./setup.sh            install packages only (idempotent, offline when done)
#   ./setup.sh build      + configure and build the Release tree (build/)
#   ./setup.sh demo       + record an emulated paper run and calibrate it
#   ./setup.sh test       + Release ctest (all but the fault matrix), then
#                           ASan+UBSan Debug ctest (all but the slow tests,
#                           with the fault matrix: rigd and the emulator
#                           under the sanitizers), then every fuzzer for 30 s
#                           (clang tree build-fuzz/)
#
# Runs as root on a fresh Debian 12 (bookworm); uses sudo only when not root.
set -euo pipefail
cd "$(dirname "$0")"

# ccache: setup.sh's trees use it when it is installed.
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libmodbus-dev libgpiod-dev gpiod
  libboost-dev libboost-system-dev libssl-dev
  libspdlog-dev libfmt-dev nlohmann-json3-dev libcli11-dev libtomlplusplus-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox can-utils mbpoll python3 python3-can python3-pymodbus python3-serial-asyncio
  qemu-system-x86 linux-image-amd64 busybox-static cpio
  systemd socat iproute2 clang-format
  clang libclang-rt-14-dev
  dpkg-dev systemd-container debootstrap ccache
  libsqlite3-dev libpqxx-dev postgresql chromium
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} packages present"
fi

JOBS=$(nproc)
# ccache, when installed, caches compiles across clones (paths relative to the clone).
LAUNCHER=()
if command -v ccache >/dev/null; then
  LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true
fi
build_release() {
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${LAUNCHER[@]}"
  cmake --build build -j "$JOBS"
}
build_fuzz() {
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRIG_FUZZ=ON "${LAUNCHER[@]}"
  cmake --build build-fuzz -j "$JOBS" --target fuzzers
}
build_asan() {
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DRIG_SANITIZE=ON \
    -DRIG_SKIP_TEST_AREAS=bench "${LAUNCHER[@]}"
  cmake --build build-asan -j "$JOBS"
}

case "${1:-}" in
  "") ;;
  build) build_release ;;
  demo)
    build_release
    exec tests/demo.sh build
    ;;
  test)
    build_release
    (cd build && ctest --output-on-failure -j "$JOBS" -LE fault --repeat until-pass:2)
    build_asan
    (cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
      ctest --output-on-failure -j "$JOBS" -LE slow --repeat until-pass:2)
    build_fuzz
    tests/fuzz/run_all.sh 30 "$JOBS"
    ;;
  *) echo "usage: ./setup.sh [build|demo|test]" >&2; exit 2 ;;
esac
