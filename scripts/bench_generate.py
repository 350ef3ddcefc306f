"""Aggregate generation speed: soot_dem.generate against pyfracval (the
Python port of FracVAL), side by side in one process on one core.

    pip install ./crates/python pyfracval
    python scripts/bench_generate.py [--count 5] [--sizes 150,500,1000]

For each N, generates COUNT monodisperse aggregates (Df 1.8, kf 1.4,
r = 14 nm, seeds 1..COUNT) with each generator, one after the other, and
prints the median CPU time (the process's, so other load on the machine does not count) and
wall time per aggregate, the total CPU time, the successes, and
each result's radius of gyration against Eq. 24's (R_g = r (N / kf)^(1/Df)).
pyfracval writes a .dat file per aggregate (into a temporary folder); its
default tuning is used (overlap tolerance 1e-6, PCA subclusters of 10 % of N),
with up to 5 attempts an aggregate as its command line makes (the time
counts them all).
Output: a Markdown table (docs/PERFORMANCE.md, aggregate generation).
"""

import argparse
import logging
import os
import statistics
import tempfile
import time

import numpy as np

import soot_dem

logging.disable(logging.CRITICAL)


def rg(pos, radii):
    c = pos.mean(axis=0)
    return float(np.sqrt(((pos - c) ** 2).sum(axis=1).mean()))


def run_soot(n, seed):
    a = soot_dem.generate(n, df=1.8, kf=1.4, seed=seed, radius=14e-9)
    return a[:, :3], a[:, 3]


def run_pyfracval(n, seed, out):
    """pyfracval as its CLI runs it: up to 5 attempts (its --max-attempts
    default), each with a seed of its own. Lengths in nanometres: at 14e-9
    its PCA stage fails on its tolerances (it is written for unit-scale radii)."""
    from pyfracval.main_runner import run_simulation

    for attempt in range(5):
        s = 1000 * seed + attempt
        cfg = {
            "N": n, "Df": 1.8, "kf": 1.4, "rp_g": 14.0, "rp_gstd": 1.0,
            "tol_ov": 1e-6, "n_subcl_percentage": 0.1, "ext_case": 0, "seed": s,
        }
        ok, pos, radii = run_simulation(seed, cfg, output_base_dir=out, seed=s)
        if ok:
            return pos * 1e-9, radii * 1e-9
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--sizes", default="150,500,1000")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"{os.cpu_count()} cores; one generator at a time, one thread (pyfracval is serial; "
          f"soot_dem.generate runs one aggregate at a time without count=)")
    print("| N | generator | aggregates ok | median CPU s / aggregate | median wall s | total CPU s | R_g / Eq. 24 (mean) |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            target = 14e-9 * (n / 1.4) ** (1 / 1.8)
            for name, gen in [("soot_dem", lambda s: run_soot(n, s)),
                              ("pyfracval", lambda s: run_pyfracval(n, s, tmp))]:
                times, walls, ratios, ok = [], [], [], 0
                for seed in range(1, args.count + 1):
                    t0, c0 = time.perf_counter(), time.process_time()
                    r = gen(seed)
                    times.append(time.process_time() - c0)
                    walls.append(time.perf_counter() - t0)
                    if r is not None and r[0] is not None:
                        ok += 1
                        ratios.append(rg(np.asarray(r[0]), np.asarray(r[1])) / target)
                ratio = f"{statistics.mean(ratios):.3f}" if ratios else "-"
                print(f"| {n} | {name} | {ok}/{args.count} | {statistics.median(times):.4g} | "
                      f"{statistics.median(walls):.4g} | {sum(times):.4g} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
