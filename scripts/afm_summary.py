#!/usr/bin/env python3
"""Tables of deposition and indentation runs for docs/VALIDATION.md (standard library only).

Usage:
  python3 scripts/afm_summary.py deposit DIR [DIR ...]
  python3 scripts/afm_summary.py indent DIR [DIR ...]
  python3 scripts/afm_summary.py paired DIR_A DIR_B

Every DIR is a run directory of `soot deposit` / `soot indent` or an ensemble
directory (its seed-S members are read). `deposit` prints one CSV row per run:
how it landed, when it anchored, its substrate contacts, the morphology before
and after, and the best rigid-body fit of the final positions onto the initial
ones (a residual far below a radius means the impact moved the aggregate as a
rigid body and did not deform it). `indent` re-reads each force_curve.csv with
the program's rule (approach and retraction split at the tip's lowest sample;
pull-off and sawtooth peaks on the retraction, with indentation.peak_drop and
load_threshold from the run's config) and prints one row per run, then the
mean and 95 % Student-t half-width of each quantity per directory. `paired`
prints the per-seed differences B - A of the indentation quantities and their
mean with its 95 % interval.
"""
import csv
import glob
import json
import math
import os
import sys

T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
       9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120,
       17: 2.110, 18: 2.101, 19: 2.093, 20: 2.086, 25: 2.060, 30: 2.042, 40: 2.021, 60: 2.000}


def t95(dof):
    if dof in T95:
        return T95[dof]
    return T95[max(k for k in T95 if k < dof)] if dof < 60 else 1.96


def mean_ci(x):
    x = [v for v in x if v is not None and math.isfinite(v)]
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), 0
    m = sum(x) / n
    if n == 1:
        return m, float("nan"), 1
    sd = math.sqrt(sum((v - m) ** 2 for v in x) / (n - 1))
    return m, t95(n - 1) * sd / math.sqrt(n), n


def members(d):
    found = sorted(glob.glob(os.path.join(d, "seed-*")), key=lambda p: int(p.rsplit("-", 1)[1]))
    return found if found else [d]


def complete(m):
    """Whether the run in m finished (a paused run's files hold a partial curve)."""
    f = os.path.join(m, "summary.json")
    return os.path.exists(f) and json.load(open(f))["stop"]["complete"] and \
        os.path.exists(os.path.join(m, "force_curve.csv"))


def seed_of(m):
    return int(m.rsplit("-", 1)[1]) if os.path.basename(m).startswith("seed-") else 0


def read_xyz(path):
    with open(path) as f:
        return [(float(r["x"]), float(r["y"]), float(r["z"])) for r in csv.DictReader(f)]


def rigid_fit(a, b):
    """Horn's quaternion fit of b onto a: (rotation angle in degrees, rms and max residual)."""
    n = len(a)
    ca = [sum(p[k] for p in a) / n for k in range(3)]
    cb = [sum(p[k] for p in b) / n for k in range(3)]
    s = [[0.0] * 3 for _ in range(3)]
    for p, q in zip(a, b):
        u = [p[k] - ca[k] for k in range(3)]
        v = [q[k] - cb[k] for k in range(3)]
        for i in range(3):
            for j in range(3):
                s[i][j] += v[i] * u[j]
    (xx, xy, xz), (yx, yy, yz), (zx, zy, zz) = s
    m = [[xx + yy + zz, yz - zy, zx - xz, xy - yx],
         [yz - zy, xx - yy - zz, xy + yx, zx + xz],
         [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
         [xy - yx, zx + xz, yz + zy, -xx - yy + zz]]
    shift = sum(abs(v) for row in m for v in row)
    for i in range(4):
        m[i][i] += shift
    q = [1.0, 0.1, 0.2, 0.3]
    for _ in range(20000):
        q2 = [sum(m[i][j] * q[j] for j in range(4)) for i in range(4)]
        norm = math.sqrt(sum(v * v for v in q2))
        q2 = [v / norm for v in q2]
        done = max(abs(q2[i] - q[i]) for i in range(4)) < 1e-15
        q = q2
        if done:
            break
    w, x, y, z = q
    r = [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]
    res = []
    for p, qq in zip(a, b):
        v = [qq[k] - cb[k] for k in range(3)]
        rv = [sum(r[i][j] * v[j] for j in range(3)) + ca[i] for i in range(3)]
        res.append(math.dist(rv, p))
    angle = 2 * math.degrees(math.acos(min(1.0, abs(w))))
    return angle, math.sqrt(sum(v * v for v in res) / n), max(res)


def deposit(dirs):
    w = csv.writer(sys.stdout)
    w.writerow(["run", "status", "stop", "first_contact_ns", "anchored_ns", "substrate_contacts",
                "max_substrate_contacts", "c_start", "c_end", "convexity_2d_start", "convexity_2d_end",
                "rotation_deg", "rigid_rms_nm", "rigid_max_nm"])
    for d in dirs:
        for m in members(d):
            f = os.path.join(m, "summary.json")
            if not os.path.exists(f):
                w.writerow([m, "missing"])
                continue
            s = json.load(open(f))
            dep, stop, i, e = s["deposition"], s["stop"], s["initial"], s["final"]
            fct = dep["first_contact_time"]
            angle, rms, mx = rigid_fit(read_xyz(os.path.join(m, "initial.csv")),
                                       read_xyz(os.path.join(m, "final.csv")))
            w.writerow([m, dep["status"], stop["reason"], "" if fct is None else f"{fct * 1e9:.2f}",
                        f"{stop['time'] * 1e9:.1f}" if stop["reason"] == "steady" else "",
                        dep["substrate_contacts"], dep["max_substrate_contacts"],
                        f"{i['coordination_number']:.4f}", f"{e['coordination_number']:.4f}",
                        f"{i['convexity_2d']:.4f}", f"{e['convexity_2d']:.4f}",
                        f"{angle:.2f}", f"{rms * 1e9:.2e}", f"{mx * 1e9:.2e}"])


def sawtooth_peaks(a, drop):
    """The program's rule (scenes::indent::curve::sawtooth_peaks)."""
    peaks, rising, best, at = [], True, float("-inf"), 0
    for k, x in enumerate(a):
        if not math.isfinite(x):
            continue
        if rising:
            if x > best:
                best, at = x, k
            elif x < best - drop and best > drop:
                peaks.append(at)
                rising, best = False, x
        elif x < best:
            best = x
        elif x > best + drop:
            rising, best, at = True, x, k
    return peaks


def read_curve(m):
    """The program's reading of force_curve.csv (scenes::indent::read_curve)."""
    s = json.load(open(os.path.join(m, "summary.json")))
    ind_cfg = s["parameters"]["indentation"]
    drop_frac, load_frac = ind_cfg["peak_drop"], ind_cfg["load_threshold"]
    with open(os.path.join(m, "force_curve.csv")) as f:
        rows = [(float(r["tip_displacement"]), float(r["filtered_force"])) for r in csv.DictReader(f)]
    disp = [r[0] for r in rows]
    a = [-r[1] for r in rows]
    turn = min(range(len(disp)), key=lambda k: (disp[k], k))
    snap = max(0.0, max(a[: turn + 1]))
    k_pull = max(range(turn, len(a)), key=lambda k: (a[k], -k))
    pull = max(0.0, a[k_pull])
    peaks = [turn + k for k in sawtooth_peaks(a[turn:], drop_frac * pull)]
    last = next((k for k in range(len(a) - 1, -1, -1) if abs(a[k]) > load_frac * pull), None)
    ind = s["indentation"]
    return dict(seed=seed_of(m), tip_particle=ind["tip_particle"], snap_in_nN=snap * 1e9,
                pull_off_nN=pull * 1e9, pull_off_nm=disp[k_pull] * 1e9, peaks=len(peaks),
                mean_peak_nN=sum(a[k] for k in peaks) / len(peaks) * 1e9 if peaks else 0.0,
                last_load_nm=disp[last] * 1e9 if last is not None else float("nan"),
                attached=ind["attached_particles"], fragments=ind["fragments"],
                n=len(read_xyz(os.path.join(m, "final.csv"))))


QUANTITIES = ["snap_in_nN", "pull_off_nN", "peaks", "mean_peak_nN", "last_load_nm", "attached", "fragments"]


def indent(dirs):
    w = csv.writer(sys.stdout)
    w.writerow(["run", "seed", "n", "tip_particle"] + QUANTITIES)
    summary = []
    for d in dirs:
        rows = [read_curve(m) for m in members(d) if complete(m)]
        for r in rows:
            w.writerow([d, r["seed"], r["n"], r["tip_particle"]] + [
                f"{r[q]:.4f}" if isinstance(r[q], float) else r[q] for q in QUANTITIES])
        summary.append((d, rows))
    print()
    w.writerow(["run", "members"] + [f"{q} (mean ± 95 %)" for q in QUANTITIES])
    for d, rows in summary:
        cells = []
        for q in QUANTITIES:
            m, h, _ = mean_ci([float(r[q]) for r in rows])
            cells.append(f"{m:.3f} ± {h:.3f}")
        w.writerow([d, len(rows)] + cells)


def paired(a, b):
    ra = {r["seed"]: r for r in (read_curve(m) for m in members(a) if complete(m))}
    rb = {r["seed"]: r for r in (read_curve(m) for m in members(b) if complete(m))}
    seeds = sorted(set(ra) & set(rb))
    w = csv.writer(sys.stdout)
    w.writerow(["seed"] + [f"d_{q}" for q in QUANTITIES])
    for s in seeds:
        w.writerow([s] + [f"{float(rb[s][q]) - float(ra[s][q]):+.4f}" for q in QUANTITIES])
    cells = []
    for q in QUANTITIES:
        m, h, _ = mean_ci([float(rb[s][q]) - float(ra[s][q]) for s in seeds])
        cells.append(f"{m:+.3f} ± {h:.3f}")
    w.writerow([f"mean ± 95 % over {len(seeds)}"] + cells)


def main(argv):
    if len(argv) < 3 or argv[1] not in ("deposit", "indent", "paired"):
        sys.exit(__doc__.split("\n\n")[1])
    if argv[1] == "deposit":
        deposit(argv[2:])
    elif argv[1] == "indent":
        indent(argv[2:])
    else:
        if len(argv) != 4:
            sys.exit("paired takes two directories")
        paired(argv[2], argv[3])


if __name__ == "__main__":
    main(sys.argv)
