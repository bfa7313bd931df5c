#!/usr/bin/env bash
# Set-up and the whole test suite: installs what is missing, builds, runs ctest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
# one BLAS thread: CHOLMOD's multithreaded OpenBLAS sums in an order that
# depends on the threads, and the needle–tissue contact amplifies the last bits
export OPENBLAS_NUM_THREADS=1
ctest --test-dir "$root/build" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
