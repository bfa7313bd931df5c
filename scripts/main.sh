#!/usr/bin/env bash
# Set-up and the main job on the simulated backend: installs what is missing,
# builds, checks the default scenario, then runs one whole trial at full
# resolution (calibrate, analyse the wound, plan, execute, grade from OCT;
# results/run/default-seed1/) and, as before, solves IK for 10,000 random
# needle poses in the OCT workspace (results/ik/default-seed1/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/build/octsuture" check-scenario "$root/scenarios/default.yaml" --out "$root/results/check-scenario/default-seed1" --force
OPENBLAS_NUM_THREADS=1 "$root/build/octsuture" run "$root/scenarios/default.yaml" --force
"$root/build/octsuture" ik "$root/scenarios/default.yaml" --random 10000 --check-collision --force
