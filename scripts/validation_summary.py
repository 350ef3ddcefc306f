#!/usr/bin/env python3
"""Summarise restructuring runs for docs/VALIDATION.md (standard library only).

Usage: python3 scripts/validation_summary.py [--repeats] RUN_DIR [RUN_DIR ...]

Every RUN_DIR is an output folder of `soot restructure` (summary.json and
timeseries.csv). Runs are grouped by their necking fraction. Per group the
script prints the mean and the 95 % Student-t half-width over the runs of the
initial and terminal coordination number, 3D and 2D convexity and Rg/r, the
coordination number at 10 ns, the time after which c and the 3D convexity
stay within 10 % of their total change of their terminal values (NaN if they
do not change), and the wall time and steps per second.

With --repeats, runs of the same aggregate (same necking and seed, e.g.
reruns under a round-off perturbation of dt) are grouped: per quantity the
script prints the mean of the per-aggregate means with its 95 % interval over
aggregates (repeats of one aggregate are not independent samples), the
pooled within-aggregate standard deviation, and the standard deviation of
the per-aggregate means.
"""
import csv
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path

# Two-sided 95 % Student-t quantiles by degrees of freedom.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
       9: 2.262, 10: 2.228, 12: 2.179, 15: 2.131, 20: 2.086, 30: 2.042}


def t95(dof):
    keys = [k for k in sorted(T95) if k <= dof]
    return T95[keys[-1]] if keys else float("nan")


def mean_ci(values):
    if any(math.isnan(v) for v in values):
        return float("nan"), float("nan"), float("nan")
    m = statistics.fmean(values)
    if len(values) < 2:
        return m, float("nan"), float("nan")
    sd = statistics.stdev(values)
    return m, t95(len(values) - 1) * sd / math.sqrt(len(values)), sd


def settle_time(t, y, frac=0.1):
    """First time after which y stays within frac of its total change of the final value;
    NaN when y does not change (by less than 0.1 % of its value)."""
    total = abs(y[-1] - y[0])
    if total <= 1e-3 * abs(y[-1]):
        return float("nan")
    tol = frac * total
    last_out = None
    for k in range(len(y)):
        if abs(y[k] - y[-1]) > tol:
            last_out = k
    return t[0] if last_out is None else t[min(last_out + 1, len(t) - 1)]


def load(run):
    s = json.loads((run / "summary.json").read_text())
    with open(run / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    t = [float(r["t"]) for r in rows]
    c = [float(r["coordination_number"]) for r in rows]
    c3 = [float(r["convexity_3d"]) for r in rows]
    i10 = min(range(len(t)), key=lambda k: abs(t[k] - 1e-8))
    r = s["parameters"]["particle"]["radius"] if "particle" in s["parameters"] else 1.4e-8
    necking = s["parameters"]["restructuring"]["necking"]
    seed = s["parameters"]["restructuring"].get("seed")
    return necking, seed, {
        "c0": s["initial"]["coordination_number"],
        "c": s["final"]["coordination_number"],
        "c10": c[i10],
        "conv3d0": s["initial"]["convexity_3d"],
        "conv3d": s["final"]["convexity_3d"],
        "conv2d0": s["initial"]["convexity_2d"],
        "conv2d": s["final"]["convexity_2d"],
        "rg0": s["initial"]["radius_of_gyration"] / r,
        "rg": s["final"]["radius_of_gyration"] / r,
        "t_c": settle_time(t, c) * 1e9,
        "t_conv3d": settle_time(t, c3) * 1e9,
        "t_end": t[-1] * 1e9,
        "wall": s["wall_seconds"],
        "sps": s["steps_per_second"],
    }


KEYS = ["c0", "c10", "c", "conv3d0", "conv3d", "conv2d0", "conv2d", "rg0", "rg",
        "t_c", "t_conv3d", "t_end", "wall", "sps"]


def repeats(groups):
    for necking in sorted(groups):
        by_seed = defaultdict(list)
        for d, seed, row in groups[necking]:
            by_seed[seed].append(row)
        sizes = " ".join(f"{seed}:{len(rs)}" for seed, rs in sorted(by_seed.items()))
        print(f"necking {necking}: {len(by_seed)} aggregates (seed:runs {sizes})")
        for k in KEYS[:11]:
            means = [statistics.fmean(r[k] for r in rs) for rs in by_seed.values()]
            within = [statistics.variance([r[k] for r in rs]) for rs in by_seed.values() if len(rs) > 1]
            m, h, sd_means = mean_ci(means)
            sd_within = math.sqrt(statistics.fmean(within)) if within else float("nan")
            print(f"  {k:9s} {m:10.3f} ± {h:.3f} over aggregates; sd within {sd_within:.3f}, "
                  f"sd of aggregate means {sd_means:.3f}")


def main(args):
    by_repeats = "--repeats" in args
    dirs = [a for a in args if a != "--repeats"]
    groups = defaultdict(list)
    for d in dirs:
        if not (Path(d) / "summary.json").is_file():
            print(f"skipping {d}: no summary.json", file=sys.stderr)
            continue
        necking, seed, row = load(Path(d))
        groups[necking].append((d, seed, row))
    if by_repeats:
        repeats(groups)
        return
    keys = KEYS
    for necking in sorted(groups):
        runs = groups[necking]
        print(f"necking {necking}: {len(runs)} runs ({', '.join(Path(d).name for d, _, _ in runs)})")
        for k in keys:
            vals = [r[k] for _, _, r in runs]
            m, h, sd = mean_ci(vals)
            per = " ".join(f"{v:.3f}" for v in vals)
            print(f"  {k:9s} {m:10.3f} ± {h:.3f} (sd {sd:.3f}; runs: {per})")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
