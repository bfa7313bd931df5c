#!/usr/bin/env python3
"""Markdown tables of a trial study from its trials.csv (`octsuture run ... --trials N`).

    scripts/trial_tables.py results/studies/trials_phantom_seed71209/trials.csv [...]

For each file: the completion line, a table of every trial that did not
complete (stage and reason), and per suture point the true relaxed
crossing's and the OCT grader's 3-D RMS against the plan, and the grader's
3-D error against the truth (RMS / max) over the complete trials; where
the CSV has them, where the grader errs: the track's angle with the
surface, the grader's point's distance from the true thread, and the error
split by the stretch of thread beside the crossing that lies within a
suture radius of the surface.
Standard library only.
"""
import csv
import math
import sys

POINTS = ("right_bite", "right_exit", "left_bite", "left_exit")


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


def number(row, key):
    try:
        v = float(row[key])
    except (KeyError, ValueError):
        return float("nan")
    return v


def where_the_grader_errs(complete, shallow_limit_m=100e-6):
    """Per point: the grader's 3-D error against the truth, its point's
    distance from the true thread, and the 3-D error split by the length of
    thread beside the true crossing that lies within a suture radius of the
    surface (where the thread stands out of the tissue, its crossing is
    not defined better than that length)."""
    lim = f"{shallow_limit_m * 1e6:.0f} µm"
    out = ["| point | track's angle with the surface, median (°) | grader − truth, 3-D RMS (µm) "
           "| grader's point from the true thread, RMS (µm) "
           f"| shallow stretch < {lim}: crossings, 3-D RMS (µm) | ≥ {lim}: crossings, 3-D RMS (µm) |",
           "|---|---|---|---|---|---|"]
    for p in POINTS:
        angle, err, off, short, long_ = [], [], [], [], []
        for r in complete:
            d = [number(r, f"{p}_oct_{a}_m") - number(r, f"{p}_truth_{a}_m") for a in "xyz"]
            if not all(math.isfinite(x) for x in d):
                continue
            e = math.sqrt(sum(x * x for x in d))
            err.append(e)
            angle.append(math.degrees(number(r, f"{p}_track_angle_rad")))
            off.append(number(r, f"{p}_grader_off_thread_m"))
            (short if number(r, f"{p}_shallow_length_m") < shallow_limit_m else long_).append(e)
        angle.sort()
        med = angle[len(angle) // 2] if angle else float("nan")
        out.append(f"| {p.replace('_', ' ')} | {med:.0f} | {rms(err) * 1e6:.0f} | {rms(off) * 1e6:.0f} "
                   f"| {len(short)}, {rms(short) * 1e6:.0f} | {len(long_)}, {rms(long_) * 1e6:.0f} |")
    return out


def tables(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return f"{path}: no trials\n"
    material = rows[0]["material"].replace("_", " ")
    complete = [r for r in rows if r["outcome"] == "complete"]
    four = sum(1 for r in complete if r["crossings"] == "4")
    by_outcome = {}
    for r in rows:
        if r["outcome"] != "complete":
            by_outcome[r["outcome"]] = by_outcome.get(r["outcome"], 0) + 1
    rest = ", ".join(f"{n} {o}" for o, n in sorted(by_outcome.items()))
    out = [f"**{material}**: {len(complete)} of {len(rows)} complete ({100.0 * len(complete) / len(rows):.0f} %)"
           + (f", {rest}" if rest else "")
           + f"; {four} of {len(complete)} complete trials made exactly four crossings.", ""]
    if by_outcome:
        causes = {}
        for r in rows:
            if r["outcome"] != "complete":
                key = f"{r['outcome']} at {r['stage']}"
                causes[key] = causes.get(key, 0) + 1
        out += ["| cause | trials |", "|---|---|"]
        out += [f"| {k} | {n} |" for k, n in sorted(causes.items(), key=lambda kv: -kv[1])]
        out.append("")
        out += ["| trial | outcome at stage | reason |", "|---|---|---|"]
        for r in rows:
            if r["outcome"] == "complete":
                continue
            msg = r["message"].replace("|", "/")
            if len(msg) > 260:
                msg = msg[:257] + " …"
            out.append(f"| {r['trial']} | {r['outcome']} at {r['stage']} | {msg} |")
        out.append("")
    out += ["| point | true relaxed crossing − plan, 3-D RMS (mm) | OCT-graded − plan, 3-D RMS (mm) "
            "| grader − truth, 3-D RMS / max (µm) |", "|---|---|---|---|"]
    all_truth, all_oct, all_err = [], [], []
    for p in POINTS:
        truth = [number(r, f"{p}_truth_3d_m") for r in complete]
        oct_ = [number(r, f"{p}_oct_3d_m") for r in complete]
        err = []
        for r in complete:
            d = [number(r, f"{p}_oct_{a}_m") - number(r, f"{p}_truth_{a}_m") for a in "xyz"]
            if all(math.isfinite(x) for x in d):
                err.append(math.sqrt(sum(x * x for x in d)))
        truth = [v for v in truth if math.isfinite(v)]
        oct_ = [v for v in oct_ if math.isfinite(v)]
        all_truth += truth
        all_oct += oct_
        all_err += err
        worst = max(err) if err else float("nan")
        out.append(f"| {p.replace('_', ' ')} | {rms(truth) * 1e3:.3f} | {rms(oct_) * 1e3:.3f} "
                   f"| {rms(err) * 1e6:.0f} / {worst * 1e6:.0f} |")
    worst = max(all_err) if all_err else float("nan")
    out.append(f"| all four | {rms(all_truth) * 1e3:.3f} | {rms(all_oct) * 1e3:.3f} "
               f"| {rms(all_err) * 1e6:.0f} / {worst * 1e6:.0f} |")
    if complete and f"{POINTS[0]}_shallow_length_m" in complete[0]:
        out += ["", *where_the_grader_errs(complete)]
    if complete and "regrasp_arc_m" in complete[0]:
        regrasped = [r for r in complete if number(r, "regrasp_arc_m") > 0.0]
        depths = sorted(number(r, "depth_fraction") for r in complete)
        line = (f"Depth {depths[0] * 100:.0f}–{depths[-1] * 100:.0f} % of the wound's, "
                f"{sum(d > 0.8 - 1e-9 for d in depths)} of {len(complete)} at 80 %; "
                f"{len(regrasped)} with a regrasp")
        if regrasped:
            line += " (trials " + ", ".join(f"{r['trial']}: {number(r, 'regrasp_arc_m') * 1e3:.2f} mm" for r in regrasped) + ")"
        out += ["", line + "."]
    walls = [number(r, "wall_s") for r in rows]
    walls = [w for w in walls if math.isfinite(w)]
    if walls:
        out += ["", f"Wall time per trial {min(walls):.0f}–{max(walls):.0f} s."]
    return "\n".join(out) + "\n"


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) >= 2 else 2
    for path in argv[1:]:
        try:
            print(tables(path))
        except (OSError, KeyError) as e:
            print(f"trial_tables.py: {path}: {e}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
