"""Sweeps: identical results on every backend and chunking, exact agreement with simulate(),
validation before any work, seeded sampling, Ctrl-C, the CLI contract (CSV + JSON, exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import maglev_sym.sweeps as sweep_mod
import maglev_sym.sweeps.blocks as sweep_blocks
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.parameters import PAPER_PLANT, PlantParams
from maglev_sym.runtime.simulation import simulate
from maglev_sym.studies.experiments import equilibrium_current
from maglev_sym.sweeps import (
    NOT_RUN,
    Sweep,
    expand,
    grid,
    normal,
    read_csv,
    run_sweep,
    uniform,
    values,
)

#: a small sweep that exercises every code path: both controllers and references,
#: random initial states and plant errors, ZOH and voltage limit (mixed per-call groups)
SMALL = dict(controller=["nested", "sliding"], reference=["sine", "bezier"], t_final=1.0,
             samples=3, seed=11,
             axes={"x1_0": uniform(0.2, 0.6), "x3_0": uniform(0.5, 6.0),
                   "plant.m": normal(0.0, 0.1), "plant.L": values(-0.1, 0.1),
                   "Ts": values(0.0, 0.004), "u_max": values(None, 25.0)})


def _same(a: dict, b: dict) -> bool:
    if list(a) != list(b):
        return False
    return all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)


@pytest.fixture(scope="module")
def small_reference():
    return run_sweep(Sweep(**SMALL), workers=1, chunk_size=10_000, progress=False)


def test_small_sweep_is_not_trivial(small_reference):
    r = small_reference
    assert len(r) == 2 * 2 * 2 * 2 * 2 * 3 and r.n_done == len(r) and not r.interrupted
    assert {"tracked", "large_error"} & set(r.outcomes())
    assert set(r.table["controller"]) == {"nested", "sliding"}


@pytest.mark.slow
def test_local_threads_processes_and_dask_give_identical_tables(small_reference, capsys):
    from distributed import Client, LocalCluster

    sw = Sweep(**SMALL)
    threads = run_sweep(sw, backend="local", workers=2, chunk_size=5, progress=True)
    procs = run_sweep(sw, backend="local", workers=2, mode="processes", chunk_size=13,
                      progress=True)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        dask = run_sweep(sw, backend="dask", client=client, chunk_size=7, progress=True)
    err = capsys.readouterr().err
    assert "sweep (local" in err and "sweep (dask" in err and "96/96" in err  # progress bars
    for r in (threads, procs, dask):
        assert _same(r.table, small_reference.table)
    assert dask.backend["name"] == "dask" and procs.backend["mode"] == "processes"


@pytest.mark.parametrize("chunk_size", [1, 4, 17])
def test_chunking_does_not_change_results(small_reference, chunk_size):
    r = run_sweep(Sweep(**SMALL), workers=2, chunk_size=chunk_size, progress=False)
    assert r.backend["chunks"] == -(-len(r) // chunk_size)
    assert _same(r.table, small_reference.table)


def _raw_simulate(x0, plant_sim, plant_ctrl, gains, refp, dt, n, hold=0, u_max=np.inf,
                  controller=0, reference=1):
    """One run through the non-batch C entry point (the one simulate() uses); u_max = inf:
    no limit (MAGLEV_NO_LIMIT)."""
    arrs = [np.ascontiguousarray(a, dtype=float) for a in (x0, plant_sim, plant_ctrl, gains, refp)]
    s, run = load_library().simulate(controller, reference, *arrs, dt, n, hold, u_max)
    return s, np.array(run.metrics, dtype=float)


def test_zero_perturbation_reproduces_the_nominal_simulation_exactly():
    x1 = [-0.1, 0.4, 0.6]
    x3 = [0.0, 0.5, equilibrium_current(0.4)]
    zero = {f"plant.{p}": 0.0 for p in PlantParams.field_names()}
    sw = Sweep(controller="nested", reference="sine", t_final=3.0,
               axes={"x1_0": values(*x1), "x3_0": values(*x3), **zero})
    res = run_sweep(sw, workers=2, progress=False)
    t = res.table
    assert len(res) == 9 and {"completed", "zero_current"} <= set(t["stop_reason"])
    block = sweep_mod.c_block(t, 0, len(res), sw)
    assert np.array_equal(block["plant_sim"], np.tile(PAPER_PLANT.as_array(), (9, 1)))
    for i in range(len(res)):
        x0 = (t["x1_0"][i], t["x2_0"][i], t["x3_0"][i])
        ref = simulate("nested", "sine", x0, t_final=3.0, dt=1e-3)
        assert t["status"][i] == ref.status_code and t["stop_reason"][i] == ref.status
        assert t["t_stop"][i] == ref.t_stop
        for k in ("final_error", "max_abs_u"):
            assert np.array_equal(t[k][i], ref.metrics[k], equal_nan=True), k
        # RMS: the C sums sequentially, simulate() uses numpy's pairwise mean
        np.testing.assert_allclose(t["rms_error"][i], ref.metrics["rms_error"], rtol=1e-12)
        if ref.completed:  # a stopped run's energy includes its failed step in the C metric
            assert t["energy"][i] == ref.metrics["energy"]
        # bit-exact against the C single-run entry point, all five metrics
        s, m = _raw_simulate(x0, PAPER_PLANT.as_array(), PAPER_PLANT.as_array(),
                             [1.0, 3.0, 1.5, 1.0], [0.4, 0.1, np.pi / 4], 1e-3, 3000)
        assert s == t["status"][i]
        got = np.array([t[k][i] for k in ("final_error", "rms_error", "max_abs_u", "energy",
                                          "t_stop")])
        if t["t_stop"][i] == 0.0:  # stopped before any step: errors undefined (nan)
            assert np.isnan(got[:3]).all() and got[3] == m[3] == 0.0
        else:
            assert np.array_equal(got, m)


def test_perturbed_plant_nominal_controller_zoh_and_gains_match_simulate():
    """plant.* perturbs the simulated plant only; Ts, u_max, gains go where they should."""
    x0 = (0.4, 0.0, equilibrium_current(0.4))
    sw = Sweep(controller="nested", reference="sine", t_final=2.0,
               axes={"x1_0": x0[0], "x3_0": x0[2], "plant.m": 0.15, "plant.Ce": -0.1,
                     "gain.omega": 1.5, "Ts": 0.004, "u_max": 30.0})
    t = run_sweep(sw, workers=1, progress=False).table
    ref = simulate("nested", "sine", x0, t_final=2.0, params=PAPER_PLANT.perturbed(m=0.15, Ce=-0.1),
                   controller_params=PAPER_PLANT, omega=1.5, sample_period=0.004, u_max=30.0)
    assert ref.completed and t["status"][0] == 0
    for k in ("final_error", "max_abs_u", "energy"):
        assert t[k][0] == ref.metrics[k], k
    assert abs(t["max_abs_u"][0] - 30.0) < 1e-12  # the limit is active
    swapped = simulate("nested", "sine", x0, t_final=2.0, params=PAPER_PLANT,
                       controller_params=PAPER_PLANT.perturbed(m=0.15, Ce=-0.1), omega=1.5,
                       sample_period=0.004, u_max=30.0)
    assert swapped.metrics["final_error"] != t["final_error"][0]


def test_tail_rms_equals_the_rms_of_the_full_trajectory_over_the_window():
    sw = Sweep(controller=["nested", "sliding"], reference="sine", t_final=3.0, tail=1.0,
               axes={"x1_0": values(0.35, 0.45), "x3_0": "equilibrium", "Ts": values(0.0, 0.003)})
    t = run_sweep(sw, workers=2, progress=False).table
    assert (t["status"] == 0).all()
    for i in range(len(t["run"])):
        r = simulate(str(t["controller"][i]), "sine", (t["x1_0"][i], 0.0, t["x3_0"][i]),
                     t_final=3.0, sample_period=t["Ts"][i] or None)
        e = (r.x[:, 0] - r.x1_ref)[-1000:]  # the last 1 s: steps 2001..3000
        np.testing.assert_allclose(t["tail_rms_error"][i], np.sqrt(np.mean(e**2)), rtol=1e-9)
        assert t["final_error"][i] == r.metrics["final_error"]  # the tail run changes nothing
    ok = t["tail_rms_error"] < sw.tol
    assert (t["outcome"][ok] == "tracked").all() and (t["outcome"][~ok] == "large_error").all()


BAD = [
    (dict(axes={"x4_0": 1.0}), "unknown axis"),
    (dict(axes={"plant.mass": uniform(-0.1, 0.1)}), "plant parameters: Ce"),
    (dict(axes={"x1_0": grid(0.5, 0.1, 5)}), "empty range"),
    (dict(axes={"x1_0": grid(0.1, 0.5, 0)}), "empty range"),
    (dict(axes={"x1_0": values()}), "empty list"),
    (dict(axes={"plant.m": uniform(0.1, 0.1)}), "empty range"),
    (dict(axes={"plant.m": values(0.0, -1.0)}), "non-positive"),
    (dict(axes={"plant.R": normal(0.0, 0.6)}, samples=50), "reduce the standard deviation"),
    (dict(axes={"gain.W": 10.0}), "not a gain of the nested"),
    (dict(axes={"gain.K": 0.5}), "alpha*K >= 2*beta"),
    (dict(axes={"Ts": values(0.0, 0.0025)}), "not a multiple of dt"),
    (dict(axes={"u_max": values(10.0, -5.0)}), "voltage limit must be > 0"),
    (dict(controller="pid"), "unknown name 'pid'"),
    (dict(samples=4), "no axis is random"),
    (dict(axes={"x1_0": grid(1.0, 2.0, 3), "x3_0": "equilibrium"}), "no equilibrium current"),
    (dict(t_final=1.0005), "not a multiple of dt"),
    (dict(axes={"x1_0": {"linspace": [0, 1]}}), "takes [lo, hi, n]"),
    (dict(tail=20.0), "tail must be a number in (0, t_final"),
    (dict(extra=1), "unknown sweep field"),
]


@pytest.mark.parametrize("kw,message", BAD)
def test_bad_definitions_raise_before_any_work(monkeypatch, kw, message):
    calls = []
    monkeypatch.setattr(sweep_blocks, "simulate_block", lambda block: calls.append(1))
    with pytest.raises(ValueError) as exc:
        run_sweep(dict(kw), backend="dask", progress=False)  # dask: not even a cluster starts
    assert message in str(exc.value)
    assert not calls


def test_seeded_random_sampling_is_reproducible():
    axes = {"x1_0": uniform(0.2, 0.6), "plant.m": normal(0.0, 0.05)}
    a = expand(Sweep(axes=axes, samples=500, seed=7))
    b = expand(Sweep(axes=dict(axes), samples=500, seed=7))
    c = expand(Sweep(axes=axes, samples=500, seed=8))
    assert _same(a, b)
    assert not np.array_equal(a["x1_0"], c["x1_0"])
    assert a["x1_0"].min() >= 0.2 and a["x1_0"].max() < 0.6
    assert abs(np.std(a["plant.m"]) - 0.05) < 0.01
    # each random axis has its own stream: adding an axis does not change the others
    d = expand(Sweep(axes={**axes, "plant.L": uniform(-0.1, 0.1)}, samples=500, seed=7))
    assert np.array_equal(a["x1_0"], d["x1_0"]) and np.array_equal(a["plant.m"], d["plant.m"])
    # grid x random: every grid point gets `samples` draws, in a fixed order
    g = expand(Sweep(axes={"Ts": values(0.0, 0.002), "plant.m": uniform(-0.1, 0.1)}, samples=4))
    assert g["Ts"].tolist() == [0.0] * 4 + [0.002] * 4 and g["sample"].tolist() == [0, 1, 2, 3] * 2


def test_ctrl_c_keeps_finished_runs_and_marks_the_rest(small_reference):
    def interrupt(n_done, n):
        if n_done >= 20:
            raise KeyboardInterrupt

    r = run_sweep(Sweep(**SMALL), workers=1, chunk_size=10, progress=False, on_chunk=interrupt)
    t = r.table
    done = t["status"] != NOT_RUN
    assert r.interrupted and 20 <= r.n_done < len(r)
    assert (t["outcome"][~done] == "not_run").all() and np.isnan(t["final_error"][~done]).all()
    ref = small_reference.table
    for k in t:  # the finished runs are exactly those of the full sweep
        assert np.array_equal(t[k][done], ref[k][done], equal_nan=t[k].dtype.kind == "f"), k


def test_csv_round_trip_is_exact(small_reference, tmp_path):
    csv, js = small_reference.write(tmp_path / "s.csv")
    assert _same(read_csv(csv), small_reference.table)
    meta = json.loads(js.read_text())
    assert Sweep.from_dict(meta["sweep"]).to_dict() == Sweep(**SMALL).to_dict()
    assert meta["n_runs"] == meta["n_done"] == 96 and "numpy" in meta["versions"]


# --------------------------------------------------------------------------- CLI
def _cli(*args):
    """``python -m maglev_sym sweep ...`` as a user runs it."""
    return subprocess.run([sys.executable, "-m", "maglev_sym", "sweep", *args],
                          capture_output=True, text=True, timeout=600)


CLI_ARGS = ["--controller", "nested", "sliding", "--t-final", "1", "--vary", "x1_0=lin:0.2,0.6,3",
            "--vary", "x3_0=equilibrium", "--vary", "plant.m=uniform:-0.1,0.1", "--samples", "2",
            "--vary", "Ts=0,0.002", "--seed", "5", "--no-progress"]


@pytest.mark.slow
def test_cli_writes_csv_and_json_equal_to_the_api(tmp_path):
    out = tmp_path / "sw.csv"
    p = _cli(*CLI_ARGS, "--out", str(out), "--workers", "2")
    assert p.returncode == 0, p.stderr
    assert "24 runs" in p.stdout and "wrote" in p.stdout
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["n_done"] == 24 and meta["interrupted"] is False
    api = run_sweep(Sweep(controller=["nested", "sliding"], t_final=1.0, samples=2, seed=5,
                          axes={"x1_0": grid(0.2, 0.6, 3), "x3_0": "equilibrium",
                                "plant.m": uniform(-0.1, 0.1), "Ts": values(0.0, 0.002)}),
                    workers=1, progress=False)
    assert _same(read_csv(out), api.table)
    # the sidecar re-runs the same sweep, here on another backend and chunking
    again = tmp_path / "again.csv"
    p = _cli("--spec", str(out.with_suffix(".json")), "--out", str(again), "--workers", "1",
             "--chunk-size", "5", "--mode", "processes", "--no-progress")
    assert p.returncode == 0, p.stderr
    assert again.read_text() == out.read_text()


@pytest.mark.parametrize("vary,message", [
    ("plant.m=-1.5", "non-positive"),
    ("plant.mass=0.1", "unknown axis"),
    ("x1_0=lin:1,0,5", "empty range"),
    ("x1_0=lin:0,1", "expected 3"),
    ("Ts=abc", "not a number"),
])
def test_cli_bad_definition_exits_2_without_traceback(tmp_path, vary, message):
    out = tmp_path / "bad.csv"
    p = _cli("--vary", vary, "--out", str(out))
    assert p.returncode == 2
    assert message in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()


TINY = dict(roa=(5, 4), crit=11, mirror=(3, 2), eq_line=5, mc=4, levels=(0.02, 0.1),
            oat=(0.01,), Ts=(0, 2), U=(None, 40), bench=4, repeats=1)


@pytest.mark.slow
def test_sweeps_report_end_to_end_on_a_tiny_size(monkeypatch, tmp_path):
    """The report pipeline (analyses -> dataclasses -> figures + Markdown) on a tiny grid."""
    from maglev_sym.analysis import sweeps as analysis
    from maglev_sym.cli import sweeps as report

    monkeypatch.setitem(analysis.SIZES, "quick", TINY)
    monkeypatch.setattr(analysis, "smallest_omegas", lambda: (2.0, 3.0))
    args = report.add_arguments(__import__("argparse").ArgumentParser()).parse_args(
        ["--figures", str(tmp_path / "f"), "--docs", str(tmp_path / "d"), "--workers", "2",
         "--no-progress", "--skip-throughput"])
    assert report.run(args) == 0
    text = (tmp_path / "d" / "SWEEPS.md").read_text()
    for heading in ("## Region of attraction", "### Which initial currents", "## Robustness",
                    "## Sampled-data limits", "## Running your own sweep"):
        assert heading in text
    # runs counted, for nc swept controllers: roa nc*5*4, mirror 2*nc*3*2, eq nc*5,
    # crit 2*nc*11, mc (2 nc + 1) cfg*2 lvl*4, oat (2 nc + 1) cfg*4 params*3 values,
    # sampled (3 nc + 2) panels*2 Ts*2 U (nc = 2: 250)
    nc = len(analysis.swept_controllers())
    n = 20 * nc + 12 * nc + 5 * nc + 22 * nc + 8 * (2 * nc + 1) + 12 * (2 * nc + 1) \
        + 4 * (3 * nc + 2)
    assert f"**quick**): {n} closed-loop runs" in text
    assert "omega = 2.00" in text and "Bezier 3.00" in text
    for name in ("roa", "robustness_rate", "robustness_error", "robustness_oat", "sampled_data"):
        assert (tmp_path / "f" / f"sweep_{name}.png").stat().st_size > 10_000
