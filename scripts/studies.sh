#!/usr/bin/env bash
# Regenerates every study committed under results/studies/ with the command
# that made it (each study's scenario.resolved.yaml records the command line
# and the commit).  Long: hours on two cores; run it in the background.
#
#   scripts/studies.sh [--list] [NAME ...]   (no NAME: all; --list: the names)
#   (OCTSUTURE_CLI=PATH runs a copy of the binary, so that a rebuild does not
#   replace it under a running study)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli="${OCTSUTURE_CLI:-$root/build/octsuture}"
out="$root/results/studies"
sc="$root/scenarios/default.yaml"
export OPENBLAS_NUM_THREADS=1

declare -A study
study[calibration_25trials_15views]="calibrate $sc --trials 25 --views 15"
# (calibration_25trials_15views_at_c47a21d: the same command's records after the noise floor's zero bins)
# the same with every view scanning the whole volume (no region about the predicted needle)
study[calibration_25trials_15views_whole_volume]="calibrate $sc --trials 25 --views 15 --set calibration.region_margin_m=0"
# the same trials on the simulated backend and over the bench's path, compared (a script of its own)
study[bench_vs_sim]="@scripts/bench_vs_sim.sh"
# the same on the exact bench (the error sources beyond the grasp, the arm's repeatability and the
# tissue's deformation off), with the region scans and with whole volumes: the calibration's accuracy
# as it was measured before those sources came in
EB="$("$root/scripts/exact_bench.sh")"
study[calibration_25trials_15views_exact_bench]="calibrate $sc --trials 25 --views 15$EB"
study[calibration_25trials_15views_exact_bench_whole_volume]="calibrate $sc --trials 25 --views 15$EB --set calibration.region_margin_m=0"
# the same with each desired pose's orientation the first drawn (not chosen among 16 for the views' spread)
study[calibration_25trials_15views_first_draws]="calibrate $sc --trials 25 --views 15 --set calibration.view_candidates=1"
study[wound_analysis_590]="wound-analysis $sc --random-wounds --trials 1000 --bscans 10 --total 590 --pictures 6"
study[wound_analysis_undercut]="wound-analysis $sc --random-wounds --trials 1000 --bscans 2 --total 120 --pictures 4 --undercut 0.4e-3,0.4e-3"
for m in phantom porcine_skin; do
  study[grading_rigid_${m}_plus]="grading $sc --rigid --trials 20 --set tissue.material=$m"
  study[grading_rigid_${m}_minus]="grading $sc --rigid --trials 20 --set tissue.material=$m --plan-offset=-80,56,-24"
  study[grading_rigid_random_$m]="grading $sc --rigid --random-wounds --trials 20 --set tissue.material=$m"
  study[grading_rigid_random_${m}_unrefined]="grading $sc --rigid --random-wounds --trials 20 --set tissue.material=$m --set grading.local_reach_m=0"
  study[grading_relaxed_$m]="grading $sc --trials 8 --set tissue.material=$m"
  study[grading_relaxed_${m}_unrefined]="grading $sc --trials 8 --set tissue.material=$m --set grading.local_reach_m=0"
  study[insertions_${m}_start1000]="insertions $sc --random-wounds --trials 100 --start 1000 --set tissue.material=$m"
  # fresh stitches after the contact made again on the surface (9c08501) and the block-side guard
  study[insertions_${m}_start3000]="insertions $sc --random-wounds --trials 100 --start 3000 --set tissue.material=$m"
  study[trials_${m}_seed52817]="run $sc --random-wounds --trials 50 --seed 52817 --set tissue.material=$m"
  study[trials_${m}_seed71209]="run $sc --random-wounds --trials 25 --seed 71209 --set tissue.material=$m"
  study[trials_${m}_seed27749]="run $sc --random-wounds --trials 50 --seed 27749 --no-pictures --set tissue.material=$m"
  study[trials_${m}_seed90731]="run $sc --random-wounds --trials 50 --seed 90731 --no-pictures --set tissue.material=$m"
  study[trials_${m}_seed46817]="run $sc --random-wounds --trials 50 --seed 46817 --no-pictures --set tissue.material=$m"
  study[trials_${m}_seed83719]="run $sc --random-wounds --trials 50 --seed 83719 --no-pictures --volumes --set tissue.material=$m"
  # the seed-83719 trials graded again from their saved volumes (run trials_${m}_seed83719 first)
  study[trials_${m}_seed83719_regraded]="regrade $sc --from $out/trials_${m}_seed83719"
  # and their wounds planned again (the floor's-middle wall points)
  study[trials_${m}_seed83719_replanned]="replan $sc --from $out/trials_${m}_seed83719"
  # the floor's-middle wall points (fresh seed)
  study[trials_${m}_seed35963]="run $sc --random-wounds --trials 50 --seed 35963 --no-pictures --volumes --set tissue.material=$m"
  # the stitch plane turned about the outer holes where the joint path refuses it flat (fresh seed)
  study[trials_${m}_seed44021]="run $sc --random-wounds --trials 50 --seed 44021 --no-pictures --volumes --set tissue.material=$m"
  # (trials_${m}_seed44021_at_829c494 and the folder of the build after it hold the same command's
  # records with every error source on, before and after the desired poses about the seen needle;
  # trials_${m}_seed44021_at_c557f60 the same after the tissue's own back substitutions)
  # graded again from their saved volumes with the side's plane started from the planned one (run trials_${m}_seed44021 first)
  study[trials_${m}_seed44021_regraded]="regrade $sc --from $out/trials_${m}_seed44021"
  # the grader's exposed tops read only near the guide circle's hole (fresh seed)
  study[trials_${m}_seed73457]="run $sc --random-wounds --trials 50 --seed 73457 --no-pictures --volumes --set tissue.material=$m"
  # phantom trial 22 of seed 73457 again, with the gap line's wall point (it failed at grading in the study)
  [ "$m" = phantom ] && study[trials_phantom_seed73457_trial22]="run $sc --random-wounds --start 22 --trials 1 --seed 73457 --no-pictures --set tissue.material=phantom"
  # phantom trial 19 of seed 73457 again, with the contact let go where the tissue closes over the tip made again on the surface (its left bite was recorded inside the wall)
  [ "$m" = phantom ] && study[trials_phantom_seed73457_trial19]="run $sc --random-wounds --start 19 --trials 1 --seed 73457 --no-pictures --volumes --set tissue.material=phantom"
  # graded again from their saved volumes with the gap line's wall point where a side's circle misses its wall (run trials_${m}_seed73457 first)
  study[trials_${m}_seed73457_regraded]="regrade $sc --from $out/trials_${m}_seed73457"
  # the procedure in the core at 29557f3: completion, one track, accuracy and the grader (fresh seed)
  study[trials_${m}_seed91573]="run $sc --random-wounds --trials 50 --seed 91573 --no-pictures --volumes --set tissue.material=$m"
  # with the regrasp where the driver would reach the tissue before the tip is out (fresh seed)
  study[trials_${m}_seed30817]="run $sc --random-wounds --trials 50 --seed 30817 --no-pictures --volumes --set tissue.material=$m"
  study[trials_${m}_seed58291]="run $sc --random-wounds --trials 50 --seed 58291 --no-pictures --set tissue.material=$m"
  # the wounds of the first trial study (the default seed, seven per material)
  study[trials_${m}_seed1]="run $sc --random-wounds --trials 7 --no-pictures --set tissue.material=$m"
  # fifteen fresh wounds; trials_${m}_seed24121_at_3277c4e holds the same command's results at 3277c4e
  study[trials_${m}_seed24121]="run $sc --random-wounds --trials 15 --seed 24121 --no-pictures --set tissue.material=$m"
  study[grading_relaxed_random_${m}_seed64117]="grading $sc --random-wounds --trials 20 --seed 64117 --set tissue.material=$m"
  # the right exit's offset against the taper point's length (the cut tip ahead of the body)
  for t in 0.3 1.0 1.5; do
    study[insertions_${m}_start3000_tip${t}mm]="insertions $sc --random-wounds --trials 20 --start 3000 --set tissue.material=$m --set needle.tip_length_m=${t}e-3"
  done
done
# seed 44021's wounds with the code before the procedure moved into the core
# (e0e674b, built in a worktree; the committed records stopped at trials 41 / 39
# and were continued from trial 14 / 13 into *_from14 / *_from13 folders)
for m in phantom porcine_skin; do
  study[trials_${m}_seed44021_e0e674b]="@scripts/reference_trials.sh"
done
# the rim clearance at which a stitch drags the rim (a script of 60 single stitches)
study[rim_sweep_seed61603]="@scripts/rim_sweep.sh"
# the grader's belief of the group index, off by ±0.02 (true: phantom 1.41, porcine skin 1.40)
for g in 1.39 1.41 1.43; do
  study[grading_group_index_phantom_$g]="grading $sc --rigid --random-wounds --trials 20 --set tissue.material=phantom --set grading.group_index.phantom=$g"
done
for g in 1.38 1.4 1.42; do
  study[grading_group_index_porcine_skin_$g]="grading $sc --rigid --random-wounds --trials 20 --set tissue.material=porcine_skin --set grading.group_index.porcine_skin=$g"
done

if [ "${1:-}" = "--list" ]; then
  printf '%s\n' "${!study[@]}" | sort
  exit 0
fi
[ -x "$cli" ] || { echo "studies.sh: no $cli; run scripts/setup.sh first" >&2; exit 1; }
names=("$@")
[ ${#names[@]} -gt 0 ] || mapfile -t names < <(printf '%s\n' "${!study[@]}" | sort)
for n in "${names[@]}"; do
  [ -n "${study[$n]:-}" ] || { echo "studies.sh: no study '$n' (try --list)" >&2; exit 2; }
  if [ "${study[$n]:0:1}" = "@" ]; then  # a study made by a script of its own
    echo "== $n: ${study[$n]:1} $out/$n"
    OCTSUTURE_CLI="$cli" "$root/${study[$n]:1}" "$out/$n"
    continue
  fi
  echo "== $n: octsuture ${study[$n]} --out $out/$n --force"
  # shellcheck disable=SC2086
  "$cli" ${study[$n]} --out "$out/$n" --force
done
