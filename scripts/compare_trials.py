#!/usr/bin/env python3
"""Two trial studies of the same wounds, compared on the trials both complete.

  scripts/compare_trials.py A.csv[,A2.csv...] B.csv[,B2.csv...]

Each side is one or more trials.csv files (comma-separated, e.g. a study and
its continuation with --start); a trial counts as complete where its
`outcome` is `complete` (or, in records older than the outcome column,
where `ok` is 1). Prints, per point, the 3-D RMS of the true relaxed
crossing against the plan (the *_truth_3d_m columns) for each side over the
trials both complete, the medians, and how many trials each side has;
then, per trial, how far apart the two sides' true crossings (against the
plan, from the *_truth_{x,y,z}_m columns) are at each point and their RMS
over the four — the same seed run two ways (e.g. the simulated backend and
the bench's path on the simulated world) should land close.
"""
import csv
import math
import statistics
import sys

from trial_tables import POINTS, rms


def load(spec):
    ran, done = {}, {}
    for path in spec.split(','):
        with open(path, newline='') as f:
            for r in csv.DictReader(f):
                t = int(r['trial'])
                ran[t] = r
                ok = r['outcome'] == 'complete' if 'outcome' in r else r.get('ok') == '1'
                if ok:
                    done[t] = r
    return ran, done


def main():
    if len(sys.argv) != 3 or sys.argv[1] in ('-h', '--help'):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    (ran_a, a), (ran_b, b) = load(sys.argv[1]), load(sys.argv[2])
    both = sorted(set(a) & set(b))
    print(f'A: {len(a)} of {len(ran_a)} complete; B: {len(b)} of {len(ran_b)} complete; both: {len(both)}')
    if not both:
        return 1
    print(f"{'point':12s} {'A RMS':>8s} {'B RMS':>8s} {'A median':>9s} {'B median':>9s}  (mm)")
    tot = {'A': 0.0, 'B': 0.0}
    for p in POINTS:
        va = [float(a[t][p + '_truth_3d_m']) * 1e3 for t in both]
        vb = [float(b[t][p + '_truth_3d_m']) * 1e3 for t in both]
        ra, rb = rms(va), rms(vb)
        tot['A'] += ra * ra / 4
        tot['B'] += rb * rb / 4
        print(f'{p:12s} {ra:8.3f} {rb:8.3f} {statistics.median(va):9.3f} {statistics.median(vb):9.3f}')
    print(f"{'all four':12s} {math.sqrt(tot['A']):8.3f} {math.sqrt(tot['B']):8.3f}")
    print('per trial, A and B apart (um): ' + ' / '.join(POINTS) + ', RMS over the four')
    every = []
    for t in both:
        apart = [math.dist([float(a[t][f'{p}_truth_{c}_m']) for c in 'xyz'], [float(b[t][f'{p}_truth_{c}_m']) for c in 'xyz']) * 1e6
                 for p in POINTS]
        every += [x * x for x in apart]
        print(f"  trial {t}: " + ' / '.join(f'{x:.1f}' for x in apart) + f", RMS {rms(apart):.1f}")
    print(f'  all: RMS {math.sqrt(sum(every) / len(every)):.1f} um')
    return 0


if __name__ == '__main__':
    sys.exit(main())
