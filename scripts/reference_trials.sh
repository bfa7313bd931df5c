#!/usr/bin/env bash
# Seed 44021's random-wound trials run by the code before the procedure moved
# into the core (commit e0e674b), for a like-for-like accuracy comparison
# with trials_<material>_seed44021 (scripts/compare_trials.py).  Builds that
# commit in a git worktree (REF_DIR, default /tmp/octsuture_ref_e0e674b) the
# first time, then runs its `octsuture run` into OUT_DIR.  Hours on two cores.
#
#   scripts/reference_trials.sh OUT_DIR   (OUT_DIR's name says the material:
#                                          trials_<material>_seed44021_e0e674b)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:?usage: reference_trials.sh OUT_DIR}"
commit=e0e674b
ref="${REF_DIR:-/tmp/octsuture_ref_$commit}"
case "$(basename "$out")" in
  trials_phantom_seed44021_*) material=phantom ;;
  trials_porcine_skin_seed44021_*) material=porcine_skin ;;
  *) echo "reference_trials.sh: '$(basename "$out")' does not name the material (trials_<material>_seed44021_$commit)" >&2; exit 2 ;;
esac
if [ ! -x "$ref/build/octsuture" ]; then
  [ -d "$ref" ] || git -C "$root" worktree add --detach "$ref" "$commit"
  cmake -S "$ref" -B "$ref/build" -DCMAKE_BUILD_TYPE=Release
  cmake --build "$ref/build" --target octsuture -j "$(nproc 2>/dev/null || echo 2)"
fi
mkdir -p "$out"
export OPENBLAS_NUM_THREADS=1
cmd=(build/octsuture run scenarios/default.yaml --random-wounds --trials 50 --seed 44021 --no-pictures
     --set "tissue.material=$material" --out "$out")
printf 'Made by the code of commit %s (its resolved scenario records neither the command line nor the commit), in %s:\n  %s\n' \
  "$commit" "$ref" "${cmd[*]}" > "$out/provenance.txt"
cd "$ref" && "${cmd[@]}"
