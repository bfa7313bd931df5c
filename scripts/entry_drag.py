#!/usr/bin/env python3
"""How far the tissue was carried before each puncture, against the stitch's error.

    scripts/entry_drag.py results/studies/trials_phantom_seed35963/trials.json [...]

At each entry the simulated needle indents the surface until the contact
force reaches the puncture force; the record's crossing list gives, per
crossing, the rest place of the material crossed (rest_T) and where the tip
was when it crossed (at_T). Their distance at an entry is how far the
dimple was carried before the tip cut in. For the complete trials, this
prints per entry (right bite, left bite) the drag's median and range, the
true relaxed crossings' 3-D error against the plan per point, and the
correlation of the right bite's drag with the right exit's error (the
tissue carried at the bite is what the needle then crosses the right wall
through). Standard library only.
"""
import json
import math
import sys

POINTS = ("right_bite", "right_exit", "left_bite", "left_exit")


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")


def pearson(a, b):
    n = len(a)
    if n < 3:
        return float("nan")
    ma, mb = sum(a) / n, sum(b) / n
    sa = math.sqrt(sum((x - ma) ** 2 for x in a))
    sb = math.sqrt(sum((y - mb) ** 2 for y in b))
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / (sa * sb) if sa > 0 and sb > 0 else float("nan")


def main(paths):
    for path in paths:
        with open(path) as f:
            trials = json.load(f)
        rows = []
        for t in trials:
            if not t.get("complete"):
                continue
            ev = t["evaluation"]
            crossings = ev.get("stitch", {}).get("crossing_list")
            if not crossings or len(crossings) != 4:
                continue
            drag = [math.dist(c["at_T"], c["rest_T"]) for c in crossings]
            plan = t["estimates"]["plan"]["points_O"]
            err = [math.dist(ev["truth_relaxed_O"][p], plan[p]) for p in POINTS]
            # the dimple carried across the wall: the puncture and the exit at one update
            across = [abs(crossings[k]["time_s"] - crossings[k + 1]["time_s"]) < 1e-9 for k in (0, 2)]
            rows.append((t.get("trial"), drag, err, across))
        print(f"## {path}\n")
        if not rows:
            print("no complete trial with a crossing list\n")
            continue
        print(f"{len(rows)} complete trials with four crossings listed\n")
        print("| entry | drag before puncture, median (min–max), mm |")
        print("|---|---|")
        for k, name in ((0, "right bite"), (2, "left bite")):
            d = sorted(r[1][k] * 1e3 for r in rows)
            print(f"| {name} | {d[len(d) // 2]:.2f} ({d[0]:.2f}–{d[-1]:.2f}) |")
        print()
        for k, (entry, wall) in enumerate((("right bite", "right wall"), ("left bite", "left exit"))):
            carried = [r for r in rows if r[3][k]]
            print(f"- the {entry}'s dimple carried across to the {wall} (puncture and exit at one update): "
                  f"{len(carried)} trials" + (f" ({', '.join(str(r[0]) for r in carried)})" if carried else ""))
        print()
        med = sorted(r[1][0] for r in rows)[len(rows) // 2]
        low = [r for r in rows if r[1][0] < med]
        high = [r for r in rows if r[1][0] >= med]
        print("| true relaxed crossing − plan, 3-D RMS (mm) | " + " | ".join(POINTS) + " |")
        print("|---|" + "---|" * len(POINTS))
        for label, sub in (("all", rows), (f"right-bite drag < {med * 1e3:.2f} mm", low),
                           (f"right-bite drag ≥ {med * 1e3:.2f} mm", high)):
            print(f"| {label} (n = {len(sub)}) | " + " | ".join(f"{rms([r[2][k] for r in sub]) * 1e3:.3f}" for k in range(4)) + " |")
        r_re = pearson([r[1][0] for r in rows], [r[2][1] for r in rows])
        print(f"\ncorrelation of the right bite's drag with the right exit's error: r = {r_re:.2f}\n")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
