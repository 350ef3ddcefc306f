"""Tests of the soot_dem package against the `soot` command it wraps.

The command is the one built by `cargo build` (or `cargo test`) in this
repository: $SOOT_BIN, else target/release/soot or target/debug/soot.
"""

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import soot_dem

ROOT = pathlib.Path(__file__).resolve().parents[3]
AUTHORS_50 = ROOT / "crates" / "analysis" / "tests" / "data" / "authors_n50.txt"


def soot_bin():
    """The `soot` binary of this checkout (a test cannot pass without it)."""
    env = os.environ.get("SOOT_BIN")
    candidates = [pathlib.Path(env)] if env else []
    candidates += [ROOT / "target" / "release" / "soot", ROOT / "target" / "debug" / "soot"]
    for c in candidates:
        if c.is_file():
            return str(c)
    raise AssertionError(f"no soot binary: set SOOT_BIN or run cargo build (looked at {candidates})")


def soot(*args, cwd=None):
    return subprocess.run([soot_bin(), *map(str, args)], capture_output=True, text=True, cwd=cwd)


def resting(n=12, seed=1):
    """A generated aggregate resting on the plane z = 0 (a deposited one, cheaply)."""
    a = soot_dem.generate(n, seed=seed)
    a[:, 2] -= (a[:, 2] - a[:, 3]).min()
    return a


def test_arrays_round_trip_through_csv_and_vtk(tmp_path):
    a = soot_dem.generate(40, seed=3)
    for fmt in ["csv", "vtk"]:
        path = tmp_path / f"a.{fmt}"
        soot_dem.write_aggregate(path, a, format=fmt)
        b = soot_dem.read_aggregate(path)
        assert b.dtype == np.float64 and b.shape == (40, 4)
        # Shortest round-trip floats: the same bits.
        assert np.array_equal(a, b), fmt


def test_generate_equals_soot_generate_to_the_byte(tmp_path):
    cli = tmp_path / "cli.csv"
    r = soot("generate", "--n", 150, "--seed", 7, "--out", cli)
    assert r.returncode == 0, r.stderr
    py = tmp_path / "py.csv"
    soot_dem.write_aggregate(py, soot_dem.generate(150, seed=7))
    assert py.read_bytes() == cli.read_bytes()
    # A batch: aggregate i of --count is generate(..., count)[i].
    r = soot("generate", "--n", 30, "--seed", 5, "--count", 3, "--out-dir", tmp_path / "batch")
    assert r.returncode == 0, r.stderr
    for i, a in enumerate(soot_dem.generate(30, seed=5, count=3)):
        p = tmp_path / f"b{i}.csv"
        soot_dem.write_aggregate(p, a)
        assert p.read_bytes() == (tmp_path / "batch" / f"agg_{i + 1:04d}.csv").read_bytes()


def test_analyze_equals_soot_analyze_json(tmp_path):
    r = soot("analyze", "--json", AUTHORS_50)
    assert r.returncode == 0, r.stderr
    assert soot_dem.analyze(str(AUTHORS_50)) == json.loads(r.stdout)
    # From an array: the same numbers as from its file.
    a = soot_dem.read_aggregate(AUTHORS_50)
    assert soot_dem.analyze(a) == json.loads(r.stdout)
    # Several: a list of dicts, each the CLI's metrics of that file.
    other = tmp_path / "g.csv"
    soot_dem.write_aggregate(other, soot_dem.generate(60, seed=2))
    r = soot("analyze", "--json", AUTHORS_50, other)
    files = json.loads(r.stdout)["files"]
    assert soot_dem.analyze([str(AUTHORS_50), str(other)]) == [f["metrics"] for f in files]
    # Undefined quantities are None, as the CLI's null.
    single = soot_dem.analyze(np.array([[0.0, 0.0, 0.0, 14e-9]]))
    assert single["fractal_prefactor"] is None and single["n"] == 1


def test_bad_input_raises_naming_the_parameter(tmp_path):
    a = soot_dem.generate(10, seed=1)
    with pytest.raises(ValueError, match=r"aggregate: expected shape \(N, 4\)"):
        soot_dem.analyze(a[:, :3].copy())
    with pytest.raises(TypeError, match="aggregate: expected dtype float64"):
        soot_dem.analyze(a.astype(np.float32))
    b = a.copy()
    b[4, 2] = np.nan
    with pytest.raises(ValueError, match="aggregate: row 4, column z is NaN"):
        soot_dem.write_aggregate(tmp_path / "x.csv", b)
    b = a.copy()
    b[1, 3] = -1.0
    with pytest.raises(ValueError, match="row 1: radius -1"):
        soot_dem.analyze(b)
    with pytest.raises(TypeError, match="aggregate: expected a numpy array"):
        soot_dem.analyze({"x": 1.0})
    with pytest.raises(TypeError, match=r"aggregate\[0\]: expected a numpy array"):
        soot_dem.analyze(a.tolist()[0])
    with pytest.raises(OSError, match="No such file"):
        soot_dem.read_aggregate(tmp_path / "missing.csv")
    (tmp_path / "bad.csv").write_text("x,y,z,r\n1,2,3\n")
    with pytest.raises(ValueError, match="missing column"):
        soot_dem.read_aggregate(tmp_path / "bad.csv")
    with pytest.raises(ValueError, match="df"):
        soot_dem.generate(20, df=3.5)
    with pytest.raises(ValueError, match="t and force: lengths 3 and 2 differ"):
        soot_dem.afm_filter(np.zeros(3), np.zeros(2), 1e9)
    with pytest.raises(ValueError, match=r"force\[1\] is inf"):
        soot_dem.afm_filter(np.zeros(3), np.array([0.0, np.inf, 0.0]), 1e9)
    # A scene's bad parameter: the CLI's message, nothing written.
    out = tmp_path / "run"
    with pytest.raises(ValueError, match="restructuring.necking = 1.5: must be in"):
        soot_dem.restructure(n=20, necking=1.5, out=out)
    assert not out.exists()
    with pytest.raises(ValueError, match="deposition.gap"):
        soot_dem.deposit(n=20, gap=-1e-9, out=out)
    with pytest.raises(ValueError, match="below the substrate"):
        soot_dem.indent(soot_dem.generate(10, seed=1), out=out)
    assert not out.exists()


def test_afm_filter_is_the_cantilevers_step_response():
    w0 = 4.4e8
    t = np.linspace(0.0, 2e-8, 2001)
    force = np.ones_like(t)
    force[0] = 0.0
    g = soot_dem.afm_filter(t, force, w0)
    # Held input: from rest, a unit step at t = 0+ (the first interval holds 0).
    dt = t[1] - t[0]
    exact = np.where(t >= dt, 1.0 - (1.0 + w0 * (t - dt)) * np.exp(-w0 * (t - dt)), 0.0)
    assert np.max(np.abs(g - exact)) < 1e-12


def test_a_short_restructure_returns_the_documented_columns(tmp_path):
    r = soot_dem.restructure(n=20, duration=2e-11, samples=10, out=tmp_path / "r")
    assert r["scene"] == "restructure" and r["stop"] == "duration"
    ts = r["timeseries"]
    header = (tmp_path / "r" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert list(ts.columns) == header
    assert header[:5] == ["t", "coordination_number", "convexity_3d", "convexity_2d", "radius_of_gyration"]
    assert len(ts["t"]) == 11 and ts["t"].iloc[-1] == pytest.approx(2e-11, rel=1e-12)
    s = r["summary"]
    assert s["scene"] == "restructure" and s["stop"]["complete"] is True
    assert s["final"]["coordination_number"] == ts["coordination_number"].iloc[-1]
    # The same run as the CLI's, to the byte.
    c = soot("restructure", "--n", 20, "--duration", 2e-11, "--samples", 10, "--quiet", "--out", tmp_path / "c")
    assert c.returncode == 0, c.stderr
    for f in ["timeseries.csv", "final.csv", "config.toml"]:
        assert (tmp_path / "r" / f).read_bytes() == (tmp_path / "c" / f).read_bytes(), f


def test_an_array_aggregate_deposits_and_indents(tmp_path):
    a = soot_dem.generate(12, seed=4)
    d = soot_dem.deposit(a, dt=2e-14, duration=2e-10, out=tmp_path / "d")
    assert d["summary"]["deposition"]["status"] in {"not_landed", "landed", "rebounding", "anchored"}
    assert (tmp_path / "d" / "input.csv").is_file()
    i = soot_dem.indent(resting(), dt=2e-14, duration=2e-10, force_samples=20, out=tmp_path / "i")
    fc = i["force_curve"]
    assert list(fc.columns) == ["t", "tip_z", "tip_displacement", "force", "filtered_force"]
    assert len(fc) == 21
    assert i["summary"]["indentation"]["fragments"] >= 1


def test_ctrl_c_pauses_a_run_and_resume_continues_it(tmp_path):
    out = tmp_path / "long"
    code = (
        # A process started in the background of a script inherits SIGINT
        # ignored, and Python then installs no KeyboardInterrupt handler: give
        # the child the handler a shell or a notebook has.
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import soot_dem\n"
        # 400,000 steps of 150 particles: seconds, so the signal 0.3 s after
        # the start lands inside the run.
        f"soot_dem.restructure(n=150, duration=2e-9, out={str(out)!r})\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not (out / "initial.csv").exists():
        assert time.time() - t0 < 120, "the run never started"
        time.sleep(0.02)
    time.sleep(0.3)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode != 0
    assert "KeyboardInterrupt" in err and "soot_dem.resume" in err, err
    assert (out / "checkpoint.bin").is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["stop"]["reason"] == "interrupted"
    r = soot_dem.resume(out)
    assert r["stop"] == "duration" and r["summary"]["steps"] == 400_000


def test_a_small_study_is_the_clis_and_resumes(tmp_path):
    args = dict(seeds="1-2", n=15, duration=5e-11)
    r = soot_dem.study("figure8", out=tmp_path / "py", jobs=1, **args)
    fr = r["summary"]["fractions"]
    assert [f["necking"] for f in fr] == [0.0, 0.7, 1.0]
    assert all(f["complete"] == 2 for f in fr)
    m = r["members"]
    assert len(m) == 6 and set(m["status"]) == {"complete"}
    assert pathlib.Path(r["figure"]).is_file()
    # The CLI's study of the same flags: the same rows but for the wall times.
    c = soot("restructure", "--study", "figure8", "--seeds", "1-2", "--n", 15, "--duration", 5e-11,
             "--quiet", "--out", tmp_path / "cli")
    assert c.returncode == 0, c.stderr
    cli = pd.read_csv(tmp_path / "cli" / "study.csv")
    assert cli.drop(columns="wall_seconds").equals(m.drop(columns="wall_seconds"))
    # Resumed complete, it runs nothing and returns the same study.
    again = soot_dem.resume(tmp_path / "py")
    assert again["summary"]["fractions"] == fr
    with pytest.raises(ValueError, match="no such study"):
        soot_dem.study("figure9", out=tmp_path / "bad")
    with pytest.raises(ValueError, match="study.seeds"):
        soot_dem.study(seeds="3-1", out=tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
