"""Twenty aggregates restructured briefly, from Python, with their mean
coordination number and convexity against time.

    pip install ./crates/python matplotlib pandas
    python examples/python/restructure_20.py [OUT_DIR]

Generates 20 aggregates (N = 150, Df 1.8, kf 1.4, seeds 1-20) with
soot_dem.generate, restructures each for 1 ns at dt = 5e-14 s without necks
(the paper's capillary force; 10 times the paper's step, validated for 0 %
necks in docs/VALIDATION.md) with soot_dem.restructure, and draws
restructure_20.png: c(t) and the 3D and 2D convexity(t) of each aggregate
(thin) and their mean (thick). Each run's files are in OUT_DIR/seed-S.
"""

import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import soot_dem

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/python-restructure-20")
out.mkdir(parents=True, exist_ok=True)
t0 = time.time()
runs = []
for seed in range(1, 21):
    agg = soot_dem.generate(150, df=1.8, kf=1.4, seed=seed)
    r = soot_dem.restructure(agg, dt=5e-14, duration=1e-9, samples=50, out=out / f"seed-{seed}")
    runs.append(r["timeseries"])
    print(f"seed {seed}: c {r['summary']['initial']['coordination_number']:.3f} -> "
          f"{r['summary']['final']['coordination_number']:.3f}")
elapsed = time.time() - t0

fig, (ax_c, ax_v) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
t_ns = runs[0]["t"] * 1e9
for ts in runs:
    ax_c.plot(t_ns, ts["coordination_number"], color="C0", lw=0.5, alpha=0.4)
    ax_v.plot(t_ns, ts["convexity_3d"], color="C1", lw=0.5, alpha=0.4)
    ax_v.plot(t_ns, ts["convexity_2d"], color="C2", lw=0.5, alpha=0.4)
mean = lambda col: np.mean([ts[col] for ts in runs], axis=0)
ax_c.plot(t_ns, mean("coordination_number"), color="C0", lw=2, label="coordination number (mean of 20)")
ax_v.plot(t_ns, mean("convexity_3d"), color="C1", lw=2, label="3D convexity")
ax_v.plot(t_ns, mean("convexity_2d"), color="C2", lw=2, label="2D convexity (mean of xy, xz, yz)")
ax_c.set_ylabel("coordination number")
ax_v.set_ylabel("convexity")
ax_v.set_xlabel("t (ns)")
ax_c.legend()
ax_v.legend()
fig.tight_layout()
fig.savefig(out / "restructure_20.png", dpi=120)
print(f"20 aggregates restructured for 1 ns in {elapsed:.1f} s; wrote {out / 'restructure_20.png'}")
