#!/usr/bin/env bash
# Set-up and the whole test suite: installs what is missing, builds, runs
# ctest; then the core's fast tests again under AddressSanitizer and
# UndefinedBehaviorSanitizer (build-asan/), and each reader's fuzz target for
# a short run from its seed corpus (build-fuzz/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
ctest --test-dir "$root/build" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
echo "== the core's fast tests under ASan + UBSan"
"$root/scripts/sanitize.sh"
echo "== the readers' fuzz targets, ${OCTSUTURE_FUZZ_SECONDS:-15} s each"
"$root/scripts/fuzz.sh" "${OCTSUTURE_FUZZ_SECONDS:-15}"
