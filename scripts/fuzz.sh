#!/usr/bin/env bash
# Builds the libFuzzer targets of the file parsers (clang, into ./build-fuzz) and runs each for a given time
# (docs/fuzzing.md). New inputs the fuzzer finds go to build-fuzz/corpus/<target>/, findings (crash-*, leak-*,
# timeout-*, oom-*) to build-fuzz/findings/<target>/, logs to build-fuzz/logs/<target>.log; the committed seeds
# in fuzz/corpus/<target>/ are read, never written.
# Usage: scripts/fuzz.sh [--seconds N (600)] [--jobs J (1): targets run at once] [--no-build] [TARGET ...]
#   TARGET: npy, bvh, calibration_toml, ... (default: every fuzz/fuzz_*.cpp)
# Needs clang and libclang-rt-14-dev (Debian: apt-get install clang libclang-rt-14-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=600
jobs=1
build=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option '$1'" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  for f in fuzz/fuzz_*.cpp; do
    t="$(basename "$f" .cpp)"; t="${t#fuzz_}"
    [ "$t" = support ] || targets+=("$t")
  done
fi
if [ "$build" = 1 ]; then
  command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ is not installed (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
  cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ -DSKELFORMER_FUZZ=ON \
    -DSKELFORMER_BUILD_TESTS=OFF -DSKELFORMER_BUILD_APPS=OFF -DSKELFORMER_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build build-fuzz -j "${SKELFORMER_JOBS:-2}" --target sf_fuzz_all
fi

run_one() {
  local t="$1" exe="build-fuzz/bin/fuzz_$1"
  [ -x "$exe" ] || { echo "fuzz.sh: $exe is missing (build first)" >&2; return 2; }
  mkdir -p "build-fuzz/corpus/$t" "build-fuzz/findings/$t" build-fuzz/logs
  local log="build-fuzz/logs/$t.log" t0 left runs=0 execs=0 n
  : >"$log"
  t0=$(date +%s)
  # A finding stops libFuzzer; it is saved and fuzzing restarts from the grown corpus until the time is spent
  # (libFuzzer's own -fork mode restarts a process per short job, and LibTorch's start-up made it 50x slower).
  # -timeout 1: an input that takes over a second is a hang; -rss/malloc limits: a header that claims a huge
  # array must be refused, not allocated. Leak reports are off: LibTorch keeps its registries to exit.
  while left=$((seconds - ($(date +%s) - t0))); [ "$left" -gt 0 ]; do
    ASAN_OPTIONS="detect_leaks=0" UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
      "$exe" -max_total_time="$left" -timeout=1 -rss_limit_mb=2560 -malloc_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="build-fuzz/findings/$t/" "build-fuzz/corpus/$t" "fuzz/corpus/$t" >"$log.run" 2>&1 || true
    n="$(grep -oE '^#[0-9]+' "$log.run" | tail -1 | tr -d '#')"
    execs=$((execs + ${n:-0}))
    runs=$((runs + 1))
    cat "$log.run" >>"$log"
  done
  rm -f "$log.run"
  echo "summary: runs $runs executions $execs seconds $(( $(date +%s) - t0 ))" >>"$log"
}

echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, ${jobs} at a time" >&2
running=0
for t in "${targets[@]}"; do
  echo "fuzz.sh: $(date +%H:%M:%S) start $t" >&2
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n || true; running=$((running - 1)); fi
done
wait || true

printf '%-24s %8s %5s %12s %8s %8s %10s %9s\n' target seconds runs executions exec/s corpus bytes findings
for t in "${targets[@]}"; do
  log="build-fuzz/logs/$t.log"
  read -r _ _ runs _ execs _ secs < <(grep '^summary:' "$log" | tail -1) || true
  files="$(find "build-fuzz/corpus/$t" "fuzz/corpus/$t" -type f | wc -l)"
  bytes="$(cat "build-fuzz/corpus/$t"/* "fuzz/corpus/$t"/* 2>/dev/null | wc -c)"
  findings="$(find "build-fuzz/findings/$t" -type f | wc -l)"
  rate=0; [ -n "${execs:-}" ] && [ "${secs:-0}" -gt 0 ] && rate=$((execs / secs)) || true
  printf '%-24s %8s %5s %12s %8s %8s %10s %9s\n' "$t" "${secs:-0}" "${runs:-0}" "${execs:-?}" "$rate" "$files" "$bytes" "$findings"
done
