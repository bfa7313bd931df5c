#!/usr/bin/env python3
"""The true relaxed crossings' offsets from the plan, per point, in the stitch's
own axes: along the planned tip's circle (positive in the needle's direction
of travel, right bite to left exit), radial (positive away from the circle's
centre) and across the stitch plane.

    scripts/crossing_offsets.py results/studies/trials_*_seed30817/trials.json

Reads the complete trials of each `octsuture run` record (trials.json): the
planned circle and points (what the pipeline planned), the OCT grade and the
grader's error against the truth (their difference is the true relaxed
crossing's offset from the plan). Prints, per record and point, the mean and
the standard deviation of each component in micrometres.
"""
import argparse
import json
import math
import sys

from trial_tables import POINTS


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def unit(a):
    n = math.sqrt(dot(a, a))
    if n == 0.0:
        raise ValueError("a zero-length axis")
    return [x / n for x in a]


def offsets(trial):
    """{point: (along, radial, across)} in metres for one complete trial."""
    plan = trial["estimates"]["plan"]
    grade = trial["estimates"]["grade"]
    truth = trial["evaluation"]["grader_error_vs_truth_O"]
    c = plan["centre_O"]
    p = plan["points_O"]
    # the stitch plane's normal, oriented so that normal × radial is the
    # direction of travel: at the right bite, towards the right exit
    n = unit(cross(sub(p["right_bite"], c), sub(p["left_exit"], c)))
    if dot(cross(n, unit(sub(p["right_bite"], c))), sub(p["right_exit"], p["right_bite"])) < 0.0:
        n = [-x for x in n]
    out = {}
    for name in POINTS:
        e = sub(grade["error_vs_plan_O"][name], truth[name])  # true − plan
        r = unit(sub(p[name], c))
        out[name] = (dot(e, cross(n, r)), dot(e, r), dot(e, n))
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("records", nargs="+", help="trials.json files written by `octsuture run`")
    args = ap.parse_args(argv)
    for path in args.records:
        try:
            with open(path) as f:
                trials = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"{path}: cannot read the trial record: {e}")
        rows = {name: [] for name in POINTS}
        used = 0
        for i, t in enumerate(trials):
            if not t.get("complete"):
                continue
            try:
                o = offsets(t)
            except (KeyError, TypeError, ValueError) as e:
                sys.exit(f"{path}: trial {i}: not a complete trial record ({e})")
            used += 1
            for name in POINTS:
                rows[name].append(o[name])
        print(f"{path}: {used} complete trials")
        if not used:
            continue
        print("| point | along the circle, mean ± sd (µm) | radial, mean ± sd (µm) | across the plane, mean ± sd (µm) |")
        print("|---|---|---|---|")
        for name in POINTS:
            cells = []
            for k in range(3):
                v = [x[k] * 1e6 for x in rows[name]]
                m = sum(v) / len(v)
                sd = math.sqrt(sum((x - m) ** 2 for x in v) / len(v))
                cells.append(f"{m:+.0f} ± {sd:.0f}")
            print(f"| {name.replace('_', ' ')} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
