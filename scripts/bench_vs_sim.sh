#!/usr/bin/env bash
# The same trials on the simulated backend and over the bench's path (backend
# hil on the simulated world: the fake EGM controller as a process of its own,
# the simulated digitizer board), compared point by point with
# scripts/compare_trials.py: default scenario trials 9-14 and the exact bench
# (the eight added error sources off) trials 4-6, random wounds, full resolution.
#
#   scripts/bench_vs_sim.sh OUT_DIR      (OCTSUTURE_CLI=PATH: the binary to run)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
B="${OCTSUTURE_CLI:-$root/build/octsuture}"
out="${1:?usage: scripts/bench_vs_sim.sh OUT_DIR}"
mkdir -p "$out"
sc="$root/scenarios/default.yaml"
EB="$("$root/scripts/exact_bench.sh")"
H="--set backend=hil --set hil.world=simulated --set hil.safety.watchdog_s=30 --yes"
# shellcheck disable=SC2086
{
  "$B" run "$sc" --trials 6 --start 9 --random-wounds --no-pictures --out "$out/simD" --force
  "$B" run "$sc" --trials 6 --start 9 --random-wounds --no-pictures $H --out "$out/hilD" --force
  "$B" run "$sc" --trials 3 --start 4 --random-wounds --no-pictures $EB --out "$out/simE" --force
  "$B" run "$sc" --trials 3 --start 4 --random-wounds --no-pictures $EB $H --out "$out/hilE" --force
}
python3 "$root/scripts/compare_trials.py" "$out/simD/trials.csv" "$out/hilD/trials.csv" | tee "$out/compare_default.txt"
python3 "$root/scripts/compare_trials.py" "$out/simE/trials.csv" "$out/hilE/trials.csv" | tee "$out/compare_exact_bench.txt"
