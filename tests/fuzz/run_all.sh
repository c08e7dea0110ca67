#!/usr/bin/env bash
# Runs every libFuzzer harness of tests/fuzz for SECONDS each over a copy of
# its seed corpus (the tree is never written), JOBS at a time (default 2).
# Builds nothing: build them first (README.md "Fuzzing"):
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja \
#     -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRIG_FUZZ=ON && ninja -C build-fuzz fuzzers
#   tests/fuzz/run_all.sh 30
# FUZZ_BIN overrides the binary folder (default build-fuzz/bin). Exits 1 if
# any fuzzer found a crash, leak, timeout or out-of-memory input, printing
# the reproducer's path; 2 on a usage error or a missing binary.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
if [[ $# -lt 1 || $# -gt 2 || ! $1 =~ ^[0-9]+$ || ! ${2:-2} =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: tests/fuzz/run_all.sh SECONDS [JOBS]" >&2
  exit 2
fi
seconds=$1
jobs=${2:-2}
bin=${FUZZ_BIN:-$root/build-fuzz/bin}

names=()
for src in "$here"/fuzz_*.cpp; do
  n=$(basename "$src" .cpp)
  names+=("${n#fuzz_}")
done
for n in "${names[@]}"; do
  if [[ ! -x $bin/fuzz_$n ]]; then
    echo "run_all: $bin/fuzz_$n missing; build with: ninja -C build-fuzz fuzzers" >&2
    exit 2
  fi
done

work=$(mktemp -d "${TMPDIR:-/tmp}/rig-fuzz.XXXXXX")
export here bin work seconds

run_one() {
  local n=$1 dir="$work/$1"
  mkdir -p "$dir/corpus" "$dir/artifacts" "$dir/tmp"
  cp -r "$here/corpus/$n/." "$dir/corpus/"
  local opts=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048
              -print_final_stats=1 -artifact_prefix="$dir/artifacts/")
  [[ -f $here/$n.dict ]] && opts+=(-dict="$here/$n.dict")
  case $n in
    control) opts+=(-max_len=20000) ;;  # past the 16384-byte request line cap
    run) opts+=(-max_len=8192) ;;
    dbc) opts+=(-max_len=16384) ;;  # whole DBC files and frames after them
  esac
  local rc=0
  TMPDIR="$dir/tmp" ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 \
    UBSAN_OPTIONS=print_stacktrace=1 \
    "$bin/fuzz_$n" "${opts[@]}" "$dir/corpus" >"$dir/log" 2>&1 || rc=$?
  local done_line execs
  done_line=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$dir/log" | tail -1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log" | tail -1)
  if ((rc == 0)); then
    printf 'fuzz_%-12s ok    %s execs  %s\n' "$n" "${execs:-?}" "${done_line#*DONE }"
  else
    printf 'fuzz_%-12s FAIL  exit %d  log %s\n' "$n" "$rc" "$dir/log"
    grep -E 'ERROR: |FUZZ_CHECK|SUMMARY|uncaught|terminate' "$dir/log" | head -5 | sed 's/^/    /'
    local art
    for art in "$dir"/artifacts/*; do
      [[ -e $art ]] && echo "    reproducer: $art  (run: $bin/fuzz_$n $art)"
    done
    return 1
  fi
}
export -f run_one

echo "run_all: ${#names[@]} fuzzers, ${seconds} s each, $jobs at a time (work: $work)"
if printf '%s\n' "${names[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one "$@"' _ {}; then
  rm -rf "$work"
  echo "run_all: no findings"
else
  echo "run_all: findings above; logs and reproducers kept in $work" >&2
  exit 1
fi
