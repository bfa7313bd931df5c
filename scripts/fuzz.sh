#!/usr/bin/env bash
# Fuzzes the readers with libFuzzer (Debian's clang and libfuzzer-14-dev):
# the scenario YAML, the campaign YAML, the URDF, the raw spectra (.octraw), the NRRD volume
# and what comes in over the network (EGM's datagrams, the plant's wire frames),
# each built with AddressSanitizer and UndefinedBehaviorSanitizer; one target per core at a time.
#
#   scripts/fuzz.sh [SECONDS [TARGET ...]]   (default: 60 s each, all six)
#
# Each target starts from its seed corpus (fuzz/corpus/TARGET, committed) and
# grows a working corpus in build-fuzz/corpus/TARGET (kept between runs).
# Limits: an input that takes over 1 s (OCTSUTURE_FUZZ_TIMEOUT: a loaded machine
# starves the fuzzer, and the limit is wall-clock time), an allocation over 64 MB or a resident
# size over 1 GB is a failure, as is any sanitizer report or crash; the
# failing input is left in build-fuzz/ (crash-*, timeout-*, oom-*, leak-*).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scenario campaign urdf octraw nrrd network)
build="$root/build-fuzz"
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (scripts/setup.sh installs it)" >&2; exit 1; }
if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DOCTSUTURE_FUZZ=ON -DOCTSUTURE_BUILD_TESTS=OFF \
    -DOCTSUTURE_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined" >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target "${targets[@]/#/fuzz_}" >/dev/null
# one target per core at a time (each is single-threaded), reported in order
fuzz_one() {
  local t="$1" corpus="$build/corpus/$1" log="$build/fuzz_$1.log"
  mkdir -p "$corpus"
  # the scenario names its URDF relative to the repository
  if (cd "$root" && "$build/fuzz/fuzz_$t" "$corpus" "$root/fuzz/corpus/$t" -max_total_time="$seconds" \
        -timeout="${OCTSUTURE_FUZZ_TIMEOUT:-1}" -malloc_limit_mb=64 -rss_limit_mb=1024 -max_len=16384 -print_final_stats=1 \
        -artifact_prefix="$build/" >"$log" 2>&1); then
    echo 0 >"$build/fuzz_$t.status"
  else
    echo 1 >"$build/fuzz_$t.status"
  fi
}
parallel="$(nproc 2>/dev/null || echo 2)"
for t in "${targets[@]}"; do
  fuzz_one "$t" &
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
done
wait
status=0
for t in "${targets[@]}"; do
  log="$build/fuzz_$t.log"
  echo "== fuzz_$t: $seconds s"
  if [ "$(cat "$build/fuzz_$t.status" 2>/dev/null)" = 0 ]; then
    grep -E "stat::number_of_executed_units|stat::slowest_unit_time_sec|stat::peak_rss_mb" "$log" | sed 's/^/   /'
    echo "   corpus: $(ls "$build/corpus/$t" | wc -l) inputs; no crash, leak, timeout or over-allocation"
  else
    status=1
    echo "   FAILED: see $log" >&2
    grep -E "ERROR|SUMMARY|Test unit written|==[0-9]+==" "$log" | head -8 >&2
  fi
done
exit $status
