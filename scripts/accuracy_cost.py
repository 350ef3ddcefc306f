#!/usr/bin/env python3
"""Accuracy against cost of the Figure 8 settings (docs/VALIDATION.md, *Figure 8 study*).

Usage: python3 scripts/accuracy_cost.py RUNS_DIR OUT_DIR [--min-seeds N]
           [--pairs F LABEL A_DIRS B_DIRS]...

RUNS_DIR holds one `soot restructure --seeds ... --jobs 1` ensemble per setting:
`ref_F{f}` at the paper's settings and `F{f}_{label}` for each candidate, f one
of 0, 0.7, 1.0. Each candidate is paired seed by seed with the reference of
its fraction; the steady-state stop is also evaluated after the fact on every
full run (the runner's rule, `--until-steady`, on the recorded time series).
Writes OUT_DIR/accuracy_necking_{f}.csv and .png: per setting the mean, sd and
95 % bound (|mean| + t * sd / sqrt(n)) of the paired differences of terminal c,
3D and 2D convexity and Rg/r, how many of them are below and above zero, and
the cost in core-seconds per member.

Cost is the CPU time of each member, read from RUNS_DIR/../logs/cpumon*.log
(lines "epoch pid utime_ticks stime_ticks out_dir", written every 2 s by a
monitor while the ensembles run, one process per ensemble); without those
logs it is the member's wall_seconds. Needs numpy, pandas, scipy, matplotlib.

--pairs adds to fraction F's table and chart (a star) setting LABEL over more
aggregates: the members of the ensemble folders B_DIRS (comma-separated,
pooled) paired by seed with those of A_DIRS, each at its last sample (a
study's stopped members at their stop), costed by B's wall_seconds.
"""
import json, os, sys, glob, re
import numpy as np, pandas as pd
from scipy import stats
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker

RUNS = os.path.abspath(sys.argv[1]) if len(sys.argv) > 2 else sys.exit(__doc__)
DOCS = sys.argv[2]
ROOT = os.path.dirname(RUNS)
MIN_SEEDS = int(sys.argv[sys.argv.index("--min-seeds") + 1]) if "--min-seeds" in sys.argv else 20
R = 14e-9
SEEDS = list(range(1, 201))
TH = {"c": 0.05, "cx3": 0.02, "cx2": 0.02}
COLS = {"c": "coordination_number", "cx3": "convexity_3d", "cx2": "convexity_2d", "rg": "radius_of_gyration"}
PAIRS = [sys.argv[k + 1:k + 5] for k, a in enumerate(sys.argv) if a == "--pairs"]
STOPS = [(5e-9, 0.02, 0.005), (5e-9, 0.01, 0.0025), (1e-8, 0.02, 0.005), (1e-8, 0.01, 0.0025),
         (2e-8, 0.02, 0.005), (2e-8, 0.01, 0.0025)]

# ---------------------------------------------------------------- CPU time per member
_cpumon = None
def cpumon():
    global _cpumon
    if _cpumon is None:
        rows = []
        for fn in sorted(glob.glob(f"{ROOT}/logs/cpumon*.log")):
            with open(fn) as f:
                for line in f:
                    p = line.split()
                    if len(p) == 5 and int(p[2]) + int(p[3]) > 0:
                        rows.append((float(p[0]), int(p[1]), (int(p[2]) + int(p[3])) / 100.0, p[4]))
        _cpumon = pd.DataFrame(rows, columns=["t", "pid", "cpu", "out"])
    return _cpumon

def member_cpu(d):
    """CPU seconds of each member of ensemble dir d (run with --jobs 1), by seed."""
    mon = cpumon()
    m = mon[mon.out == d]
    if m.empty:
        return {}
    done = []
    for s in SEEDS:
        f = f"{d}/seed-{s}/summary.json"
        if os.path.exists(f):
            done.append((os.path.getmtime(f), s))
    done.sort()
    out = {}
    # a resumed ensemble may have several pids: treat each pid's series separately
    for pid, g in m.groupby("pid"):
        g = g.sort_values("t")
        t0, t1 = g.t.iloc[0], g.t.iloc[-1]
        prev = 0.0
        for (te, s) in done:
            if te < t0 - 5 or te > t1 + 5:
                continue
            c = float(np.interp(te, g.t.values, g.cpu.values))
            out[s] = c - prev
            prev = c
    return out

# ---------------------------------------------------------------- loading
def load(name):
    """Complete members of ensemble `name`, and of `nameb` (more seeds of the same setting) if it exists."""
    mem = load_dir(f"{RUNS}/{name}")
    if os.path.isdir(f"{RUNS}/{name}b"):
        mem.update(load_dir(f"{RUNS}/{name}b"))
    return mem


def load_dir(d):
    cpu = member_cpu(d)
    mem = {}
    for s in SEEDS:
        sj = f"{d}/seed-{s}/summary.json"
        if not os.path.exists(sj):
            continue
        js = json.load(open(sj))
        if not js.get("stop", {}).get("complete", True):
            continue
        ts = pd.read_csv(f"{d}/seed-{s}/timeseries.csv")
        mem[s] = dict(ts=ts, steps=js["steps"], wall=js["wall_seconds"], cpu=cpu.get(s, np.nan),
                      dt=js["dt"], K=js.get("slow_every", 1), final=js["final"],
                      duration=js["parameters"]["restructuring"]["duration"])
    return mem

def steady_stop_row(ts, window, ctol, xtol):
    """The runner's rule: first sample row at time t >= window such that, over the rows with
    time >= t - window*(1+1e-9) (at least 3 rows), max-min of c <= ctol and of 3D convexity <= xtol.
    Returns the row index, or the last row if it never triggers."""
    t = ts.t.values; c = ts.coordination_number.values; x = ts.convexity_3d.values
    for i in range(len(t)):
        if t[i] < window:
            continue
        lo = t[i] - window * (1 + 1e-9)
        j = np.searchsorted(t, lo, side="left")
        if i - j + 1 < 3:
            continue
        if c[j:i+1].max() - c[j:i+1].min() <= ctol and x[j:i+1].max() - x[j:i+1].min() <= xtol:
            return i
    return len(t) - 1

EARLY = [5e-9, 1e-8, 2e-8]


def at_time(ts, t, q):
    """The sampled value of quantity q at the row nearest time t."""
    k = int(np.argmin(np.abs(ts.t.values - t)))
    return float(ts[COLS[q]].values[k])


def terminal(m, stop=None):
    ts = m["ts"]
    i = len(ts) - 1 if stop is None else steady_stop_row(ts, *stop)
    row = ts.iloc[i]
    frac = row.t / ts.t.iloc[-1]
    return dict(c=row.coordination_number, cx3=row.convexity_3d, cx2=row.convexity_2d,
                rg=row.radius_of_gyration / R, t_stop=row.t, frac=frac,
                steps=m["steps"] * frac, wall=m["wall"] * frac, cpu=m["cpu"] * frac)

def bound(d):
    d = np.asarray(d, float); n = len(d)
    mean = d.mean(); sd = d.std(ddof=1) if n > 1 else np.nan
    return mean, abs(mean) + stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n), sd

def paired(r, tb, ta, seeds, means=True):
    """Into row r, per quantity: the paired differences tb - ta over seeds (mean, sd, 95 % bound, how
    many below and above zero) and, with `means`, the mean of tb."""
    for q in ["c", "cx3", "cx2", "rg"]:
        d = [tb[s][q] - ta[s][q] for s in seeds]
        mean, b, sd = bound(d)
        if means:
            r[f"{q}_mean"] = np.mean([tb[s][q] for s in seeds])
        r[f"d{q}_mean"] = mean; r[f"d{q}_sd"] = sd; r[f"d{q}_bound95"] = b
        # A shift the bound cannot resolve may still show in its sign, aggregate by aggregate.
        r[f"d{q}_below"] = int(sum(x < 0 for x in d)); r[f"d{q}_above"] = int(sum(x > 0 for x in d))


def meets(r, n):
    """Whether every bound of row r is within its threshold, over at least MIN_SEEDS aggregates."""
    return bool(all(r[f"d{q}_bound95"] <= TH[q] for q in TH)) and n >= MIN_SEEDS

# ---------------------------------------------------------------- settings
def label(name):
    return name.split("_", 1)[1] if "_" in name else name

def settings_for(F):
    tag = {0.0: "F0", 0.7: "F0.7", 1.0: "F1.0"}[F]
    names = [os.path.basename(p) for p in sorted(glob.glob(f"{RUNS}/{tag}_*"))]
    names = [n for n in names if not (n.endswith("b") and n[:-1] in names)]
    return f"ref_{tag}", names, tag

def stop_label(st):
    w, c, x = st
    return f"stop {w*1e9:g}ns ({c:g},{x:g})"

def analyse(F):
    refname, names, tag = settings_for(F)
    ref = load(refname)
    if not ref:
        print(f"{refname}: no complete members yet"); return None
    reft = {s: terminal(m) for s, m in ref.items()}
    rows = []
    for name in [refname] + names:
        mem = ref if name == refname else load(name)
        seeds = sorted(set(mem) & set(reft))
        if len(seeds) < 3:
            continue
        any_m = mem[seeds[0]]
        for st in [None] + STOPS:
            tv = {s: terminal(mem[s], st) for s in seeds}
            r = dict(setting=("paper (dt 5e-15)" if name == refname else label(name)) + ("" if st is None else " + " + stop_label(st)),
                     run=name, dt=any_m["dt"], slow_every=any_m["K"],
                     until_steady=st is not None,
                     steady_window=np.nan if st is None else st[0],
                     coordination_tolerance=np.nan if st is None else st[1],
                     convexity_tolerance=np.nan if st is None else st[2],
                     n=len(seeds),
                     steps_per_member=np.mean([tv[s]["steps"] for s in seeds]),
                     stop_time_ns_mean=np.mean([tv[s]["t_stop"] for s in seeds]) * 1e9,
                     stop_time_ns_max=np.max([tv[s]["t_stop"] for s in seeds]) * 1e9,
                     wall_s_per_member=np.mean([tv[s]["wall"] for s in seeds]),
                     cpu_s_per_member=np.nanmean([tv[s]["cpu"] for s in seeds]))
            paired(r, tv, reft, seeds)
            r["meets"] = meets(r, len(seeds))
            # Early on the trajectories of one aggregate are still correlated, so a
            # systematic error of the setting shows there with a small sd (full runs only).
            for t_at in EARLY:
                for q in ["c", "cx3", "cx2"]:
                    if st is None:
                        d = [at_time(mem[s]["ts"], t_at, q) - at_time(ref[s]["ts"], t_at, q) for s in seeds]
                        mean, b, sd = bound(d)
                    else:
                        mean, b, sd = np.nan, np.nan, np.nan
                    key = f"{q}_at{t_at * 1e9:g}ns"
                    r[f"d{key}_mean"] = mean; r[f"d{key}_sd"] = sd; r[f"d{key}_bound95"] = b
            rows.append(r)
    # Round-off controls: RUNS_DIR/ctl{f}_{label}_perturbed (and its `b` dir of more seeds) is setting
    # F{f}_{label} rerun with dt changed in the 13th digit; its paired differences from that setting are chaos alone, the
    # spread an unbiased setting shows against the reference.
    for cdir in sorted(glob.glob(f"{RUNS}/ctl{tag[1:]}_*_perturbed")):
        label_ = os.path.basename(cdir)[len(f"ctl{tag[1:]}_"):-len("_perturbed")]
        base, ctl = load(f"{tag}_{label_}"), load(os.path.basename(cdir))
        seeds = sorted(set(base) & set(ctl))
        if len(seeds) < 3:
            continue
        r = dict(setting=f"round-off control ({label_})", run=os.path.basename(cdir), dt=np.nan,
                 slow_every=np.nan, until_steady=False, n=len(seeds), control=True,
                 cpu_s_per_member=np.nanmean([ctl[s]["cpu"] for s in seeds]),
                 wall_s_per_member=np.mean([ctl[s]["wall"] for s in seeds]))
        tb = {s: terminal(base[s]) for s in seeds}
        tc = {s: terminal(ctl[s]) for s in seeds}
        paired(r, tc, tb, seeds, means=False)
        # The bound an unbiased setting would show with as many aggregates as the reference pairs.
        n_ref = len(reft)
        r["n_reference"] = n_ref
        for q in ["c", "cx3", "cx2", "rg"]:
            r[f"d{q}_unbiased_bound95"] = stats.t.ppf(0.975, n_ref - 1) * r[f"d{q}_sd"] / np.sqrt(n_ref)
        r["meets"] = False
        rows.append(r)
    for f, lab, a_dirs, b_dirs in PAIRS:
        if abs(float(f) - F) > 1e-12:
            continue
        a, b = {}, {}
        for d in a_dirs.split(","):
            a.update(load_dir(os.path.abspath(d)))
        for d in b_dirs.split(","):
            b.update(load_dir(os.path.abspath(d)))
        seeds = sorted(set(a) & set(b))
        ta = {s: terminal(a[s]) for s in seeds}
        tb = {s: terminal(b[s]) for s in seeds}
        r = dict(setting=f"{lab}, {len(seeds)} aggregates", run="--pairs", dt=b[seeds[0]]["dt"],
                 slow_every=b[seeds[0]]["K"], until_steady=True, n=len(seeds), wide=True,
                 wall_s_per_member=np.mean([b[s]["wall"] for s in seeds]),
                 cpu_s_per_member=np.mean([b[s]["wall"] for s in seeds]))
        paired(r, tb, ta, seeds)
        r["meets"] = meets(r, len(seeds))
        rows.append(r)
    df = pd.DataFrame(rows)
    if df.empty:
        print(f"F={F}: nothing to pair yet"); return None
    fs = {0.0: "0", 0.7: "0.7", 1.0: "1.0"}[F]
    df.to_csv(f"{DOCS}/accuracy_necking_{fs}.csv", index=False, float_format="%.6g")
    plot(df, F, fs)
    return df

def plot(df, F, fs):
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.8), sharex=True)
    names = {"c": "coordination number c", "cx3": "3D convexity", "cx2": "2D convexity"}
    x = df.cpu_s_per_member.values
    if np.all(np.isnan(x)):
        x = df.wall_s_per_member.values
    for ax, q in zip(axes, ["c", "cx3", "cx2"]):
        wide = df.get("wide", pd.Series(False, index=df.index)).fillna(False).astype(bool).values
        full = ~df.until_steady.values.astype(bool) & ~wide
        if wide.any():
            ax.scatter(x[wide], df[f"d{q}_bound95"][wide], marker="*", s=160, zorder=4,
                       c=np.where(df.meets[wide], "tab:green", "tab:red"), label="more aggregates (--pairs)")
            for k in np.flatnonzero(wide):
                ax.annotate(df.setting.values[k], (x[k], df[f"d{q}_bound95"].values[k]), fontsize=6.5,
                            xytext=(4, -10), textcoords="offset points")
        ax.scatter(x[full], df[f"d{q}_bound95"][full], marker="o", s=40, c=np.where(df.meets[full], "tab:green", "tab:red"), zorder=3, label="full 50 ns")
        stop = ~full & ~wide
        ax.scatter(x[stop], df[f"d{q}_bound95"][stop], marker="^", s=22, c=np.where(df.meets[stop], "tab:green", "tab:orange"), alpha=0.8, zorder=2, label="post-hoc steady stop")
        for xi, yi, lab, f in zip(x, df[f"d{q}_bound95"], df.setting, full):
            # Full runs and the 20-ns stop the study uses; the CSV has every stop.
            if f:
                ax.annotate(lab.replace("paper (dt 5e-15)", "paper"), (xi, yi), fontsize=6.5,
                            xytext=(3, 3), textcoords="offset points")
            elif "20ns (0.02" in lab:
                ax.annotate("20-ns stop", (xi, yi), fontsize=6, color="tab:orange",
                            xytext=(3, -9), textcoords="offset points")
        ctl = df.get("control", pd.Series(False, index=df.index)).fillna(False).astype(bool).values
        if ctl.any():
            for k in np.flatnonzero(ctl):
                sd = df[f"d{q}_sd"].values[k]
                n = int(df.n.values[k])
                ax.axhline(stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n), color="tab:purple", ls=":", lw=1.2,
                           label=f"round-off control: t sd / sqrt(n), n = {n}")
        early = f"d{q}_at5ns_bound95"
        if early in df:
            e = full & ~ctl & df[early].notna().values & (df.setting.values != "paper (dt 5e-15)")
            ax.scatter(x[e], df[early][e], marker="D", s=22, c="tab:blue", zorder=3, label="the same at t = 5 ns")
        ax.axhline(TH[q], color="k", ls="--", lw=1, label=f"threshold ±{TH[q]}")
        ax.set_xscale("log"); ax.set_title(names[q])
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("CPU core-seconds per member (log)")
        ax.set_ylabel("95 % bound of |paired difference| vs paper settings")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, loc="center right")
    fig.suptitle(f"Necking fraction {F:g}: accuracy against cost, seeds paired with the paper's settings (green: meets all three bounds)")
    fig.tight_layout()
    fig.savefig(f"{DOCS}/accuracy_necking_{fs}.png", dpi=130)
    plt.close(fig)

if __name__ == "__main__":
    pd.set_option("display.width", 250); pd.set_option("display.max_columns", 40); pd.set_option("display.max_rows", 200)
    for F in [0.0, 0.7, 1.0]:
        df = analyse(F)
        if df is not None:
            print(f"\n=== F = {F}")
            print(df[["setting", "n", "steps_per_member", "cpu_s_per_member", "wall_s_per_member", "stop_time_ns_mean",
                      "dc_mean", "dc_bound95", "dcx3_mean", "dcx3_bound95", "dcx2_mean", "dcx2_bound95", "drg_mean", "drg_bound95", "meets"]].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
