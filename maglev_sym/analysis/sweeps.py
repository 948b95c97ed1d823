"""The sweep analyses: region of attraction, robustness to plant error, sampled-data limits,
throughput.  Each function runs its sweeps and returns a dataclass of the results;
:mod:`maglev_sym.reports.sweeps` renders them (figures + ``docs/SWEEPS.md``).
"""

from __future__ import annotations

import os
import platform
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..controllers import controllers
from ..paper.printed import SECTION4
from ..runtime.simulation import simulate
from ..sweeps import Sweep, grid, run_sweep, uniform, values
from ..symbolic.equilibrium import equilibrium_current
from . import voltage_region as VR
from .compare import scaled_omega
from .tracking import HORIZON, TAIL, TOL, tracks_result
from .tuning import smallest_omega

PAPER_X0 = SECTION4["x0_rest_to_rest"]  # the paper's start, read literally

__all__ = ["SIZES", "TOL_STRICT", "TOL_LOOSE", "T_SINE", "T_BEZIER", "TAIL", "PLANT_ERR",
           "CLASSES", "MERGE", "PAPER_CONTROLLERS", "swept_controllers", "SweepRunner", "classify", "tracks",
           "intervals", "bridged", "RegionOfAttraction", "CriticalCurrent", "Robustness",
           "SampledData", "Throughput", "VoltageRegion", "voltage_region",
           "region_of_attraction", "critical_current",
           "robustness", "sampled_data", "throughput", "smallest_omegas"]

# the definition of a run that tracks (tolerance, horizons, steady-state window): one
# place, shared with the comparison (maglev_sym/analysis/tracking.py)
TOL_STRICT, TOL_LOOSE = TOL, 1e-2  # rad: steady-state RMS error of a "tracking" run
T_SINE, T_BEZIER = HORIZON["sine"], HORIZON["bezier"]
PLANT_ERR = ("Ce", "m", "L", "R")
#: the paper's two controllers (the throughput benchmark runs the first)
PAPER_CONTROLLERS = ("nested", "sliding")


def swept_controllers() -> tuple[str, ...]:
    """Every registered controller, in registry order: the maps, the robustness and the
    sampled-data tables have one entry per controller (a new plugin appears without a
    change here)."""
    return tuple(controllers())

#: problem sizes: quick (make sweeps) and full (make sweeps-full)
SIZES = {
    "quick": dict(roa=(81, 57), crit=201, mirror=(11, 8), eq_line=101, mc=160,
                  levels=(0.01, 0.02, 0.05, 0.1, 0.2),
                  oat=(0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3),
                  Ts=(0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 15, 20, 25, 30, 40, 50),
                  U=(None, 80, 60, 50, 45, 40, 35, 32, 30, 28, 26, 24, 22, 20, 18, 15, 12, 10),
                  bench=400, repeats=3),
    # a seconds-long run of every analysis (tests): not a result
    "smoke": dict(roa=(6, 4), crit=5, mirror=(3, 2), eq_line=5, mc=3, levels=(0.02, 0.1),
                  oat=(0.01,), Ts=(0, 1, 5), U=(None, 30), bench=4, repeats=1),
    "full": dict(roa=(201, 113), crit=801, mirror=(26, 15), eq_line=501, mc=1000,
                 levels=(0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2),
                 oat=tuple(float(v) for v in np.geomspace(1e-3, 0.3, 30)),
                 Ts=tuple(range(0, 61)),
                 U=(None,) + tuple(float(v) for v in np.round(np.geomspace(80, 5, 48), 2)),
                 bench=2000, repeats=3),
}

#: outcome classes of the maps
CLASSES = ["tracked", "large_error", "zero_current", "zero_air_gap", "no_real_current", "blowup",
           "nonfinite", "other"]
MERGE = 3  # gaps of at most this many grid points are bridged when listing intervals


def _slug(name: str) -> str:
    """A file-name stem of a configuration name (``nested, on reference`` -> ``nested_on_reference``)."""
    return "_".join("".join(ch if ch.isalnum() else " " for ch in name).split())


def classify(outcome: np.ndarray) -> np.ndarray:
    """Outcomes, with every name outside :data:`CLASSES` mapped to ``other``."""
    o = np.asarray(outcome).astype(object)
    o[~np.isin(o, CLASSES)] = "other"
    return o.astype(str)


def tracks(t: dict, tol: float) -> np.ndarray:
    """Completed, and RMS e over the steady-state window below tol."""
    return (t["status"] == 0) & (t["tail_rms_error"] < tol)


def sweep_of(reference, **kw) -> Sweep:
    """A sweep of one reference with its horizon and steady-state window."""
    return Sweep(reference=reference, t_final=T_SINE if reference == "sine" else T_BEZIER,
                 tail=TAIL[reference], tol=TOL_STRICT, **kw)


def runs_of(mask, merge=0) -> list[tuple[int, int]]:
    """Index ranges [i, j] of True in mask; gaps of <= merge False entries are bridged."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    out = [[idx[0], idx[0]]]
    for i in idx[1:]:
        if i - out[-1][1] - 1 <= merge:
            out[-1][1] = i
        else:
            out.append([i, i])
    return [(int(a), int(b)) for a, b in out]


def intervals(x, mask, merge=0) -> list[tuple[float, float]]:
    """Runs of True in mask (x sorted) as (first x, last x); gaps <= merge points bridged."""
    return [(float(x[a]), float(x[b])) for a, b in runs_of(mask, merge)]


def bridged(mask, outcome, merge=MERGE) -> dict:
    """Outcomes of the False points inside the bridged runs: ``{outcome: count}``."""
    inside = np.zeros(len(mask), bool)
    for a, b in runs_of(mask, merge):
        inside[a:b + 1] = True
    return dict(sorted(Counter(np.asarray(outcome)[inside & ~mask].tolist()).items()))


class SweepRunner:
    """Runs sweeps with fixed backend options; counts the runs and the simulation time.

    Parameters
    ----------
    size : {"quick", "full"}
        Key of :data:`SIZES`.
    tables : Path, optional
        Folder where every run table is written (CSV + JSON).
    run_kw : dict
        Keyword arguments of :func:`maglev_sym.sweeps.run_sweep` (backend, workers, ...).
    """

    def __init__(self, size: str = "quick", tables: Path | None = None, run_kw: dict | None = None):
        self.size, self.p = size, SIZES[size]
        self.tables, self.run_kw = tables, dict(run_kw or {})
        self.n_runs, self.t_sim = 0, 0.0

    def run(self, sweep: Sweep, name: str) -> dict:
        """Run ``sweep``; return its table (KeyboardInterrupt if it was interrupted)."""
        res = run_sweep(sweep, **self.run_kw)
        if res.interrupted:
            raise KeyboardInterrupt
        self.n_runs += len(res)
        self.t_sim += res.elapsed
        if self.tables is not None:
            res.write(self.tables / f"{name}.csv")
        return res.table


def smallest_omegas() -> tuple[float, float]:
    """Smallest working omega of the time-scaled nested controller: (sine, bezier).

    "Working" is this report's own definition (:mod:`.tracking`: completes its horizon
    with tail RMS error below TOL_STRICT), not the final-sample criterion of
    :func:`maglev_sym.analysis.tuning.tracks` (docs/REPRODUCTION.md's thresholds), so that the
    omega rows of the robustness and sampled-data tables track at zero model error."""
    return tuple(smallest_omega(ref, PAPER_X0, t_final=HORIZON[ref], tol=TOL_STRICT,
                                works=tracks_result(ref, TOL_STRICT)).omega
                 for ref in ("sine", "bezier"))


# ------------------------------------------------------------------ region of attraction
@dataclass
class RegionOfAttraction:
    """Outcome maps over (x1(0), x3(0)) for both controllers, the mirror check, and the line
    along the equilibrium current."""

    x1: np.ndarray
    x3: np.ndarray
    table: dict
    cls: np.ndarray  # (n_controllers, n1, n3) outcome classes
    ok: np.ndarray  # (n_controllers, n1, n3) tracks
    mirror_shape: tuple[int, int]
    n_mirror: int
    mismatches: int
    xe: np.ndarray  # angles of the equilibrium line
    eq_ok: np.ndarray  # (n_controllers, ne)
    eq_outcome: np.ndarray  # (n_controllers * ne,)
    controllers: tuple = PAPER_CONTROLLERS


def region_of_attraction(runner: SweepRunner) -> RegionOfAttraction:
    """Region of attraction of every controller on the sinusoid (see docs/SWEEPS.md)."""
    p = runner.p
    ctrl = list(swept_controllers())
    nc = len(ctrl)
    n1, n3 = p["roa"]
    x1 = np.linspace(-1.0, 1.5, n1)
    x3 = np.linspace(0.0, 14.0, n3)
    sw = sweep_of("sine", controller=ctrl,
                  axes={"x1_0": grid(-1.0, 1.5, n1), "x3_0": grid(0.0, 14.0, n3)})
    t = runner.run(sw, "roa")
    cls = classify(t["outcome"]).reshape(nc, n1, n3)
    ok = tracks(t, TOL_STRICT).reshape(nc, n1, n3)
    # mirror check: outcome at -x3 equals the outcome at +x3
    m1, m3 = p["mirror"]
    xm3 = np.linspace(0.5, 14.0, m3)
    mir = [runner.run(sweep_of("sine", controller=ctrl,
                               axes={"x1_0": grid(-1.0, 1.5, m1), "x3_0": values(*(s * xm3))}),
                      f"roa_mirror_{k}")
           for k, s in (("pos", 1.0), ("neg", -1.0))]
    n_mirror = len(mir[0]["outcome"])
    mism = int(np.count_nonzero(mir[0]["outcome"] != mir[1]["outcome"]))
    # along the equilibrium current
    ne = p["eq_line"]
    eq = runner.run(sweep_of("sine", controller=ctrl,
                             axes={"x1_0": grid(-1.0, 1.5, ne), "x3_0": "equilibrium"}), "roa_eq")
    eq_ok = tracks(eq, TOL_STRICT).reshape(nc, ne)
    xe = np.linspace(-1.0, 1.5, ne)
    return RegionOfAttraction(x1, x3, t, cls, ok, (m1, m3), n_mirror, mism, xe, eq_ok,
                              eq["outcome"], tuple(ctrl))


@dataclass
class CriticalCurrent:
    """Per angle: the x3(0) intervals from which each controller tracks."""

    n_points: int
    #: (x1(0), scanned max x3(0), equilibrium current, [intervals per controller], step,
    #: [outcomes in the bridged gaps per controller])
    rows: list = field(default_factory=list)
    controllers: tuple = PAPER_CONTROLLERS


def critical_current(runner: SweepRunner) -> CriticalCurrent:
    """Scan x3(0) at x1(0) = -0.1 and 0.4 rad."""
    nc = runner.p["crit"]
    ctrl = swept_controllers()
    k_all = range(len(ctrl))
    out_rows = []
    for a, hi in ((-0.1, 4.0), (0.4, 8.0)):
        t = runner.run(sweep_of("sine", controller=list(ctrl),
                                axes={"x1_0": a, "x3_0": grid(0.0, hi, nc)}), f"crit_{a:+.1f}")
        x3 = np.linspace(0.0, hi, nc)
        ok = tracks(t, TOL_STRICT).reshape(len(ctrl), nc)
        out = t["outcome"].reshape(len(ctrl), nc)
        gaps = [bridged(ok[k], out[k]) for k in k_all]
        out_rows.append((a, hi, equilibrium_current(a),
                         [intervals(x3, ok[k], MERGE) for k in k_all], hi / (nc - 1), gaps))
    return CriticalCurrent(nc, out_rows, ctrl)


# ------------------------------------------------------------------ robustness
@dataclass
class Robustness:
    """Monte Carlo and one-at-a-time plant errors for each start/controller configuration."""

    omega_sine: float
    i_eq: float
    i_eq04: float
    #: (name, controller, start axes, colour, line style)
    configs: list
    mc: int
    levels: tuple
    oat: tuple
    deltas: np.ndarray  # the one-at-a-time grid of relative errors
    mc_res: dict  # (name, level) -> table
    oat_res: dict  # (name, parameter) -> table


def configs(omega_sine: float) -> list:
    """The start/controller configurations of the robustness analysis: every registered
    controller from the two starts, and the time-scaled nested controller from the paper's
    x0 (colour: the controller; line style: the start)."""
    s1 = {"x1_0": 0.4, "x3_0": equilibrium_current(0.4)}
    s2 = {"x1_0": PAPER_X0[0], "x3_0": equilibrium_current(PAPER_X0[0])}
    ctrl = swept_controllers()
    colour = {c: f"C{i % 10}" for i, c in enumerate(ctrl)}
    out = [(f"{c}, on reference", c, s1, colour[c], "-") for c in ctrl]
    out += [(f"{c}, x1(0)=-0.1 eq.", c, s2, colour[c], "--") for c in ctrl]
    out.append((f"nested w={omega_sine:.2f}, paper x0", "nested",
                {"x1_0": PAPER_X0[0], "x3_0": PAPER_X0[2], "gain.omega": omega_sine},
                "k", ":"))
    return out


def robustness(runner: SweepRunner, omega_sine: float) -> Robustness:
    """Plant-parameter errors (Ce, m, L, R), nominal controller, sinusoid."""
    mc, levels, oat = runner.p["mc"], runner.p["levels"], runner.p["oat"]
    cfgs = configs(omega_sine)
    mc_res = {}
    for name, ctrl, start, _, _ in cfgs:
        for lvl in levels:
            ax = dict(start, **{f"plant.{p}": uniform(-lvl, lvl) for p in PLANT_ERR})
            mc_res[name, lvl] = runner.run(sweep_of("sine", controller=ctrl, samples=mc, seed=2026,
                                                    axes=ax), f"robust_{_slug(name)}_{lvl:g}")
    d = np.array(sorted({0.0, *oat, *(-v for v in oat)}))
    oat_res = {}
    for name, ctrl, start, _, _ in cfgs:
        for p in PLANT_ERR:
            oat_res[name, p] = runner.run(sweep_of("sine", controller=ctrl,
                                                   axes=dict(start, **{f"plant.{p}": values(*d)})),
                                          f"oat_{_slug(name)}_{p}")
    return Robustness(omega_sine, equilibrium_current(PAPER_X0[0]), equilibrium_current(0.4),
                      cfgs, mc, levels, oat, d, mc_res, oat_res)


# ------------------------------------------------------------------ sampled data
@dataclass
class SampledData:
    """Zero-order-hold period x voltage limit maps, their contiguous limits, and a full
    trajectory at each Ts limit."""

    omega_sine: float
    omega_bezier: float
    i_eq: float
    i_eq04: float
    Ts: list
    U: list
    #: (name, controller, start axes, {reference: omega} or {} or None (sine only))
    rows: list
    refs: list  # (reference, horizon)
    res: dict  # (name, reference) -> table
    limits: dict  # (name, reference) -> {"Ts": {tol: ...}, "U": {tol: ...}, "peak": V}
    #: (name, reference) -> max |e| over the window at the loose Ts limit, or the stop reason
    confirm: dict


def limits_of(t: dict, Ts, U) -> dict:
    """Ends of the contiguous tracking ranges in Ts (no limit) and u_max (continuous)."""
    nT, nU = len(Ts), len(U)
    out = {"Ts": {}, "U": {}}
    e = t["tail_rms_error"].reshape(nT, nU)
    st = t["status"].reshape(nT, nU)
    out["peak"] = float(t["max_abs_u"].reshape(nT, nU)[0, 0])
    for tol in (TOL_STRICT, TOL_LOOSE):
        ok = (st == 0) & (e < tol)
        col = ok[:, 0]  # no voltage limit, increasing Ts (index 0 = continuous)
        k = 0
        while k + 1 < nT and col[k + 1]:
            k += 1
        out["Ts"][tol] = None if not col[0] else Ts[k]
        row = ok[0, :]  # continuous, decreasing u_max (index 0 = none)
        k = 0
        while k + 1 < nU and row[k + 1]:
            k += 1
        out["U"][tol] = False if not row[0] else U[k]
    return out


def sampled_data(runner: SweepRunner, omega_sine: float, omega_bezier: float) -> SampledData:
    """Sample period x voltage limit, both references."""
    Ts = [v * 1e-3 for v in runner.p["Ts"]]
    U = list(runner.p["U"])
    i_eq, i_eq04 = equilibrium_current(PAPER_X0[0]), equilibrium_current(0.4)
    s1 = {"x1_0": 0.4, "x3_0": i_eq04}
    s2 = {"x1_0": PAPER_X0[0], "x3_0": i_eq}
    paper = {"x1_0": PAPER_X0[0], "x3_0": PAPER_X0[2]}
    ctrl = swept_controllers()
    rows = [(f"{c}, x1(0)=-0.1 eq.", c, s2, {}) for c in ctrl]
    rows.append(("nested w*, paper x0", "nested", paper,
                 {"sine": omega_sine, "bezier": omega_bezier}))
    rows += [(f"{c}, on reference", c, s1, None) for c in ctrl]
    refs = [("bezier", T_BEZIER), ("sine", T_SINE)]
    res = {}
    for name, ctrl, start, om in rows:
        for ref, _ in refs:
            if om is None and ref == "bezier":
                continue  # "on the reference" is a sinusoid start
            ax = dict(start, Ts=values(*Ts), u_max=values(*U))
            if om:
                ax["gain.omega"] = om[ref]
            res[name, ref] = runner.run(sweep_of(ref, controller=ctrl, axes=ax),
                                        f"sampled_{_slug(name)}_{ref}")
    limits = {}
    for name, _, _, _ in rows:  # the order of the figure's panels and of the table
        for ref, _ in refs:
            if (name, ref) in res:
                limits[name, ref] = limits_of(res[name, ref], Ts, U)
    confirm = {}
    for (name, ref), lim in limits.items():
        _, ctrl, start, om = next(r for r in rows if r[0] == name)
        ts_l = lim["Ts"][TOL_LOOSE]
        if ts_l is None:
            continue
        r = simulate(ctrl, ref, (start["x1_0"], 0.0, start["x3_0"]),
                     t_final=T_SINE if ref == "sine" else T_BEZIER,
                     sample_period=ts_l or None, omega=(om or {}).get(ref))
        tail = r.t > r.t[-1] - TAIL[ref] + 1e-9
        confirm[name, ref] = (float(np.max(np.abs(r.x[tail, 0] - r.x1_ref[tail])))
                              if r.completed else r.status)
    return SampledData(omega_sine, omega_bezier, i_eq, i_eq04, Ts, U, rows, refs, res, limits,
                       confirm)


# ------------------------------------------------------------------ voltage limit
@dataclass
class VoltageRegion:
    """The guaranteed no-clip region of the nested controller (analysis.voltage_region):
    per (omega, u_max) the radius by the bound (B) and by the exact linear-region |u|,
    and closed-loop runs started inside (0.98 rho) and outside (3 rho) that region."""

    omega_scaled: float
    #: (omega, u_max) -> {"bound": RegionResult, "exact": RegionResult,
    #: "checks": {(which, scale): RegionCheck}}
    cases: dict
    n_check: int


def voltage_region(n_check: int = 16, workers: int | None = None) -> VoltageRegion:
    """Radii of the guaranteed region for every case of ``REGION_CASES`` and the check."""
    w_s = scaled_omega()
    cases = {}
    for om, um in VR.REGION_CASES:
        w = w_s if om is None else om
        res = {which: VR.guaranteed_radius(um, w, which, n_dirs=200, n_times=32)
               for which in ("bound", "exact")}
        checks = {}
        for which, rr in res.items():
            if rr.rho > 0:
                for scale in (0.98, 3.0):
                    checks[which, scale] = VR.check_region(rr.rho, um, w, scale, n_check,
                                                           workers=workers)
        cases[w, um] = dict(res, checks=checks)
    return VoltageRegion(w_s, cases, n_check)


# ------------------------------------------------------------------ throughput
@dataclass
class Throughput:
    """Runs per second of each backend (interleaved repeats), and the machine's load."""

    n: int
    repeats: int
    steps: int
    cases: list  # (name, run_sweep keyword arguments)
    rates: dict  # name -> [runs/s per repeat]
    cpu_rate: dict  # name -> [runs per CPU-second] (thread backends)
    overhead: dict  # name -> [wall - simulation time, s]
    load_before: float
    load_after: float
    cores: int
    machine: str


def throughput(runner: SweepRunner) -> Throughput:
    """The same sweep on every backend; raises AssertionError if any table differs."""
    n, reps = runner.p["bench"], runner.p["repeats"]
    sw = Sweep(controller=PAPER_CONTROLLERS[0], reference="sine", t_final=T_SINE,
               axes={"x1_0": grid(0.3, 0.5, n), "x3_0": "equilibrium"})
    cases = [("local, threads, 1 worker", dict(backend="local", workers=1)),
             ("local, threads, 2 workers", dict(backend="local", workers=2)),
             ("local, processes, 2 workers", dict(backend="local", workers=2,
                                                 mode="processes")),
             ("dask, LocalCluster, 2 workers (processes)", dict(backend="dask", workers=2))]
    load0 = os.getloadavg()[0]
    rates = {name: [] for name, _ in cases}
    cpu_rate = {name: [] for name, _ in cases}
    over = {name: [] for name, _ in cases}
    ref = None
    for _ in range(reps):  # interleaved, so that a change of machine load hits every case
        for name, kw in cases:
            t0, c0 = time.perf_counter(), time.process_time()
            r = run_sweep(sw, progress=False, **kw)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if r.interrupted:
                raise KeyboardInterrupt
            rates[name].append(r.runs_per_second)
            over[name].append(wall - r.elapsed)
            if kw.get("mode", "threads") == "threads" and kw["backend"] == "local":
                cpu_rate[name].append(len(r) / cpu)
            if ref is None:
                ref = r.table
            if not all(np.array_equal(ref[k], r.table[k], equal_nan=ref[k].dtype.kind == "f")
                       for k in ref):
                raise AssertionError(f"{name}: table differs from the first backend")
    load1 = os.getloadavg()[0]
    return Throughput(n, reps, sw.n_steps, cases, rates, cpu_rate, over, load0, load1,
                      os.cpu_count(), platform.machine())
