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

With --rigid-fit it also prints what no placement of the plan could beat: the
3-D RMS over the four points after moving the planned points by one shift for
all trials, and after moving each trial's by the rigid motion that best fits
its true crossings (which needs the truth; the circle's four crossings move
together with it at best).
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


def mat_vec(m, v):
    return [dot(row, v) for row in m]


def best_rotation(p, q):
    """The rotation R minimising sum |R p_i − q_i|² for centred point lists
    (Horn's unit quaternion: the top eigenvector of a symmetric 4×4 matrix,
    by power iteration on it shifted positive)."""
    s = [[sum(a[i] * b[j] for a, b in zip(p, q)) for j in range(3)] for i in range(3)]
    (xx, xy, xz), (yx, yy, yz), (zx, zy, zz) = s
    n = [[xx + yy + zz, yz - zy, zx - xz, xy - yx],
         [yz - zy, xx - yy - zz, xy + yx, zx + xz],
         [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
         [xy - yx, zx + xz, yz + zy, -xx - yy + zz]]
    shift = sum(abs(x) for row in n for x in row) + 1e-300
    for i in range(4):
        n[i][i] += shift
    v = [1.0, 0.0, 0.0, 0.0]
    for _ in range(500):
        w = mat_vec(n, v)
        norm = math.sqrt(dot(w, w))
        v = [x / norm for x in w]
    w0, x, y, z = v
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w0 * z), 2 * (x * z + w0 * y)],
            [2 * (x * y + w0 * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w0 * x)],
            [2 * (x * z - w0 * y), 2 * (y * z + w0 * x), 1 - 2 * (x * x + y * y)]]


def rigid_fit_residuals(planned, true):
    """true − (R planned + t) for the best rigid motion (R, t)."""
    cp = [sum(c) / len(planned) for c in zip(*planned)]
    ct = [sum(c) / len(true) for c in zip(*true)]
    p = [sub(x, cp) for x in planned]
    q = [sub(x, ct) for x in true]
    r = best_rotation(p, q)
    return [sub(b, mat_vec(r, a)) for a, b in zip(p, q)]


def true_errors(trial):
    """{point: true relaxed crossing − plan} (the OCT grade's error less the grader's own)."""
    grade = trial["estimates"]["grade"]["error_vs_plan_O"]
    truth = trial["evaluation"]["grader_error_vs_truth_O"]
    return {name: sub(grade[name], truth[name]) for name in POINTS}


def planned_and_true(trial):
    plan = trial["estimates"]["plan"]["points_O"]
    errors = true_errors(trial)
    planned = [plan[name] for name in POINTS]
    return planned, [[a + e for a, e in zip(plan[name], errors[name])] for name in POINTS]


def rms3(vectors):
    return math.sqrt(sum(dot(v, v) for v in vectors) / len(vectors))


def offsets(trial):
    """{point: (along, radial, across)} in metres for one complete trial."""
    plan = trial["estimates"]["plan"]
    errors = true_errors(trial)
    c = plan["centre_O"]
    p = plan["points_O"]
    # the stitch plane's normal, oriented so that normal × radial is the
    # direction of travel: at the right bite, towards the right exit
    n = unit(cross(sub(p["right_bite"], c), sub(p["left_exit"], c)))
    if dot(cross(n, unit(sub(p["right_bite"], c))), sub(p["right_exit"], p["right_bite"])) < 0.0:
        n = [-x for x in n]
    out = {}
    for name in POINTS:
        e = errors[name]
        r = unit(sub(p[name], c))
        out[name] = (dot(e, cross(n, r)), dot(e, r), dot(e, n))
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("records", nargs="+", help="trials.json files written by `octsuture run`")
    ap.add_argument("--rigid-fit", action="store_true",
                    help="also the RMS after one shift for all trials and after each trial's best rigid motion")
    args = ap.parse_args(argv)
    for path in args.records:
        try:
            with open(path) as f:
                trials = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"{path}: cannot read the trial record: {e}")
        rows = {name: [] for name in POINTS}
        pairs = []
        used = 0
        for i, t in enumerate(trials):
            if not t.get("complete"):
                continue
            try:
                o = offsets(t)
                pairs.append(planned_and_true(t))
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
        if args.rigid_fit:
            errors = [sub(b, a) for planned, true in pairs for a, b in zip(planned, true)]
            mean = [sum(c) / len(errors) for c in zip(*errors)]
            fitted = [r for planned, true in pairs for r in rigid_fit_residuals(planned, true)]
            print(f"3-D RMS over the four points: {rms3(errors) * 1e3:.3f} mm as planned; "
                  f"{rms3([sub(e, mean) for e in errors]) * 1e3:.3f} mm after one shift for all trials; "
                  f"{rms3(fitted) * 1e3:.3f} mm after each trial's best rigid motion")


if __name__ == "__main__":
    main(sys.argv[1:])
