#!/usr/bin/env bash
# Set-up and the main job on the simulated backend: installs what is missing,
# builds, then checks the default scenario, solves IK for 10,000 random
# needle poses in the OCT workspace (results/ik/default-seed1/) and takes a
# synthetic OCT volume of the simulated world, the needle over the wound, at a
# quarter of the lateral sampling (results/scan/default-seed1/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/build/octsuture" check-scenario "$root/scenarios/default.yaml" --out "$root/results/check-scenario/default-seed1"
"$root/build/octsuture" ik "$root/scenarios/default.yaml" --random 10000 --check-collision
"$root/build/octsuture" scan "$root/scenarios/default.yaml" --reduced
