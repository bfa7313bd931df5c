#!/usr/bin/env bash
# The test suite built with AddressSanitizer and UndefinedBehaviorSanitizer
# (GCC) into build-asan/, and run; any report fails the test that made it.
#
#   scripts/sanitize.sh           the fast tests of the core (the campaign files too) and the bench links (as CI runs them:
#                                 a clean build and run of these take about 3 min on 2 cores)
#   scripts/sanitize.sh --unit    every fast test (ctest -L unit; with the calibration, perception and
#                                 planning libraries: about 8 min to build on 2 cores)
#   scripts/sanitize.sh --all     the whole suite (simulation tests included)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-asan"
jobs="$(nproc 2>/dev/null || echo 2)"
# EIGEN_MALLOC_ALREADY_ALIGNED=1: Eigen takes malloc's blocks as 16-byte
# aligned in the uninstrumented libraries (PCL's clouds) and, without it,
# not in ours (Eigen assumes nothing of a sanitizer's malloc), so a cloud
# allocated in one and freed in the other would go through two allocation
# schemes; AddressSanitizer's malloc is 16-byte aligned on x86-64 too.
# (Configured every time: a tree configured with other flags is rebuilt.)
# -O1 (as AddressSanitizer's documentation suggests) and -g1 (line tables:
# a report's stack names file and line), assertions on: about half the
# compile time of -O2 -g.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=None -DOCTSUTURE_BUILD_BENCHMARKS=OFF \
  "-DCMAKE_CXX_FLAGS=-O1 -g1 -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -DEIGEN_MALLOC_ALREADY_ALIGNED=1" \
  "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined" "-DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=address,undefined" >/dev/null
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
core=(se3_test robot_model_test ik_test collision_test needle_test scenario_test campaign_test output_file_test egm_stream_test
      egm_codec_test digitizer_test alazar_digitizer_test)
case "${1:-}" in
  --all)
    cmake --build "$build" -j "$jobs" >/dev/null
    # (an hour a test: under the sanitizers the five-wound trials take
    # 950-1,010 s two at a time, near ctest's default of 1,500 s)
    ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 3600 ;;
  --unit)
    cmake --build "$build" -j "$jobs" --target "${core[@]}" calibration_test wound_analysis_test suture_planner_test >/dev/null
    ctest --test-dir "$build" --output-on-failure -j "$jobs" -L unit ;;
  "")
    cmake --build "$build" -j "$jobs" --target "${core[@]}" >/dev/null
    # the unit-labelled tests of those executables (and the architecture check)
    ctest --test-dir "$build" --output-on-failure -j "$jobs" -L unit -E '^(Calibration|WoundAnalysis|SuturePlanner)' ;;
  *) echo "sanitize.sh: unknown option '$1' (--unit, --all)" >&2; exit 2 ;;
esac
