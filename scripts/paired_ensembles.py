#!/usr/bin/env python3
"""Compare two ensembles of the same aggregates, paired by seed (standard library only;
docs/VALIDATION.md, "Multiple time stepping over whole runs").

Usage: python3 scripts/paired_ensembles.py [--times 5,20] A_DIR[,A_DIR...] B_DIR[,B_DIR...]

A and B are each one or more ensemble folders of `soot restructure --seeds`
(comma-separated; their members are pooled), complete or still running.
Members are paired by seed; a seed counts only if its run is complete (its
summary.json says so) in both A and B. For the coordination
number, 3D and 2D convexity and Rg/r (r read from each member's config.toml)
the script prints, at each time of --times (ns; the sample nearest to it) and
at the end: the mean and 95 % Student-t half-width of A and of B over the
seeds, and of the per-seed difference B - A, with that mean in standard errors
and the number of seeds where B < A.

Pairing removes the spread between aggregates only while the two trajectories
of one aggregate stay correlated; the script also prints the ratio of the sd
of the differences to the sd of A (about 1.41 when they are uncorrelated).
"""
import csv
import json
import math
import statistics
import sys
import tomllib
from pathlib import Path

QUANTITIES = ["coordination_number", "convexity_3d", "convexity_2d", "radius_of_gyration"]
LABELS = ["c", "3D convexity", "2D convexity", "Rg/r"]

# Two-sided 95 % Student-t quantiles by degrees of freedom.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
       9: 2.262, 10: 2.228, 12: 2.179, 15: 2.131, 20: 2.086, 25: 2.060, 30: 2.042,
       40: 2.021, 60: 2.000}


def t95(dof):
    keys = [k for k in sorted(T95) if k <= dof]
    return T95[keys[-1]] if keys else float("nan")


def members(dirs):
    """Seed -> (times in ns, rows of the four quantities with Rg in units of r)."""
    out = {}
    for d in dirs.split(","):
        for member in sorted(Path(d).glob("seed-*")):
            summary = member / "summary.json"
            if not summary.exists() or not json.load(open(summary))["stop"]["complete"]:
                continue  # not started, paused or failed
            seed = int(member.name.removeprefix("seed-"))
            radius = tomllib.load(open(member / "config.toml", "rb"))["particle"]["radius"]
            times, rows = [], []
            for r in csv.DictReader(open(member / "timeseries.csv")):
                times.append(float(r["t"]) * 1e9)
                v = [float(r[q]) for q in QUANTITIES]
                v[3] /= radius
                rows.append(v)
            if seed in out:
                sys.exit(f"seed {seed} appears twice in {dirs}")
            out[seed] = (times, rows)
    return out


def at(member, t):
    times, rows = member
    if t is None:
        return rows[-1]
    i = min(range(len(times)), key=lambda k: abs(times[k] - t))
    return rows[i]


def mean_ci(values):
    m = statistics.fmean(values)
    s = statistics.stdev(values) if len(values) > 1 else float("nan")
    return m, t95(len(values) - 1) * s / math.sqrt(len(values)), s


def main(argv):
    times = [5.0, 20.0]
    if len(argv) >= 2 and argv[0] == "--times":
        times = [float(x) for x in argv[1].split(",")]
        argv = argv[2:]
    if len(argv) != 2:
        sys.exit(__doc__)
    a, b = members(argv[0]), members(argv[1])
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        sys.exit("fewer than two seeds are complete in both A and B")
    print(f"{len(seeds)} seeds paired: A = {argv[0]}, B = {argv[1]}")
    for t in times + [None]:
        end = f"end (t = {a[seeds[0]][0][-1]:g} ns)"
        print(f"\n{end if t is None else f't = {t:g} ns'}")
        for k, label in enumerate(LABELS):
            va = [at(a[s], t)[k] for s in seeds]
            vb = [at(b[s], t)[k] for s in seeds]
            d = [y - x for x, y in zip(va, vb)]
            ma, ha, sa = mean_ci(va)
            mb, hb, _ = mean_ci(vb)
            md, hd, sd = mean_ci(d)
            se = sd / math.sqrt(len(d))
            below = sum(1 for x in d if x < 0)
            ratio = sd / sa if sa > 0 else float("nan")
            # Identical members (B a copy of A, or a quantity that cannot move) have sd 0.
            in_se = f"{md / se:+.1f} se" if se > 0 else ("identical" if md == 0 else "sd 0")
            print(f"  {label:13s} A {ma:.4f} ± {ha:.4f}   B {mb:.4f} ± {hb:.4f}   "
                  f"B-A {md:+.4f} ± {hd:.4f} ({in_se}, B<A in {below}/{len(d)}, "
                  f"sd(B-A)/sd(A) {ratio:.2f})")


if __name__ == "__main__":
    main(sys.argv[1:])
