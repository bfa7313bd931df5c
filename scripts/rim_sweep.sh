#!/usr/bin/env bash
# Scripted stitches whose bite lands nearer and nearer the wound's rim: at
# what rim clearance the needle drags the rim instead of cutting it (the
# planner's planning.plan.rim_margin_widths).  Each stitch is one
# `octsuture insertions --trials 1 --inside-planner-limits` with the wound set
# by keys; the widths step the needle body's circle's meeting with the level
# outward from the rim in 0.05 mm (the rim_clearance_m column, since 2f0435d,
# is where the tip's circle, of a 0.12 mm larger radius, goes into the rest
# surface)
#
#   scripts/rim_sweep.sh OUT_DIR      (OCTSUTURE_CLI=PATH: the binary to run)
#
# OUT_DIR/rim_sweep.csv gathers every stitch's row (insertions.csv's columns,
# after the sweep's own: material, depth_m asked, depth fraction asked);
# OUT_DIR/commands.txt the command of each; OUT_DIR/runs/ each run's output.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cli="${OCTSUTURE_CLI:-$root/build/octsuture}"
out="${1:?usage: rim_sweep.sh OUT_DIR}"
sc="$root/scenarios/default.yaml"
export OPENBLAS_NUM_THREADS=1
mkdir -p "$out/runs"
: > "$out/commands.txt"
csv="$out/rim_sweep.csv"
header_done=0
run() {  # material shape depth_m fraction step
  local m=$1 shape=$2 d=$3 f=$4 c=$5
  local w name
  w=$(awk -v c="$c" 'BEGIN { printf "%.6g", (5.386 - 2 * c) * 1e-3 }')
  name="${m}_${shape}_d${d}_f${f}_c${c}"
  local cmd=("$cli" insertions "$sc" --seed 61603 --trials 1 --depth-fraction "$f" --inside-planner-limits --set "tissue.material=$m"
             --set "wound.shape=$shape" --set "wound.width_m=$w" --set "wound.depth_m=$d" --out "$out/runs/$name" --force)
  echo "${cmd[*]}" >> "$out/commands.txt"
  echo "== $name"
  "${cmd[@]}" > "$out/runs/$name.log" 2>&1 || { echo "rim_sweep.sh: $name failed (see $out/runs/$name.log)" >&2; exit 1; }
  if [ $header_done = 0 ]; then
    echo "material,asked_depth_m,asked_depth_fraction,$(head -1 "$out/runs/$name/insertions.csv")" > "$csv"
    header_done=1
  fi
  echo "$m,$d,$f,$(tail -1 "$out/runs/$name/insertions.csv")" >> "$csv"
}
for m in phantom porcine_skin; do
  for shape in u notch; do
    for c in 0.00 0.05 0.10 0.15 0.20 0.25 0.30; do
      run "$m" "$shape" 1.2e-3 0.8 "$c"     # shallow: the paper's 80 % depth
      run "$m" "$shape" 1.92e-3 0.5 "$c"    # deep at half depth: a taller, thinner rim
    done
  done
done
for c in 0.35 0.40 0.45 0.50; do run porcine_skin u 1.92e-3 0.5 "$c"; done
echo "wrote $csv"
