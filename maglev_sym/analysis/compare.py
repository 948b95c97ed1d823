"""Comparison of every registered controller (and the scaled nested and super-twisting rows).

Runs every controller of the registry (:func:`maglev_sym.controllers.controllers`, so a
new plugin appears here without a change) plus the bandwidth-scaled nested controller at
the omega of the rig rule (:func:`maglev_sym.analysis.tuning.recommend_omega`) and the super-twisting
gains of that bandwidth, on the paper's sine
reference from the equilibrium current (x0 = (0.4, 0, 5.4655)), 2 periods (16 s),
dt = 1 ms.  ``maglev-sym compare`` (:mod:`maglev_sym.cli.compare`) writes the results as
``docs/CONTROLLERS.md`` and ``figures/compare_*.png`` (:mod:`maglev_sym.reports.compare`).

Metrics (a run that stops early, or whose beam crossed sin x1 = 0, gets no metrics):

* tail RMS error: sqrt(mean((x1 - x1*)^2)) over the logged steps of the last period,
  t in [8, 16] s;
* peak |u|: the maximum over the logged inputs (one per step, at the step start);
* energy: the integral of u^2 as the simulator accumulates it, ``res.metrics["energy"]``,
  i.e. per RK4 step dt (u1^2 + 2 u2^2 + 2 u3^2 + u4^2) / 6 over the four stage inputs;
* region of attraction: the area of the (x1(0), x3(0)) grid cells (x2(0) = 0) from which
  the run completes with tail RMS < 1e-3 rad (a sweep, :mod:`maglev_sym.sweeps`);
* largest working Ts: the end of the contiguous range of zero-order-hold periods of
  :data:`TS_GRID` that meet the target with the exact model and |u| <= 30 V.

Robustness: the controller's model wrong by +-5 % on one of Ce, m, R, L
(``controller_params=PlantParams().perturbed(name=+-0.05)``), and on all four at once
in :data:`N_RANDOM` seeded random combinations (each relative error uniform in
[-5 %, 5 %]), in continuous time and under a zero-order hold Ts = 1, 2, 5 ms, always
with |u| <= 30 V; the target is a tail RMS error under 1e-3 rad.

Robustness as numbers (:mod:`.margins`): the gain, phase and delay margins, the
sensitivity peak and the noise-to-input gain of each row's loop linearised at the
equilibria 0.3, 0.4 and 0.5 rad and cut at the plant input, and the tail RMS of the
firmware loop (x1, x3 measured, ZOH 5 ms, |u| <= 30 V) with and without one sample of
measurement delay.

The runs are independent, so they go through a thread pool (the C call releases the
GIL); results do not depend on the number of workers.

Run with ``maglev-sym compare`` (``--help``: the options; ``--full`` a finer
region-of-attraction grid).
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ..controllers import controllers
from ..controllers.super_twisting import gains_for_bandwidth
from ..files.signals import interruption
from ..paper.printed import SECTION4
from ..plants import default_plant
from ..runtime.parameters import PlantParams
from ..runtime.simulation import simulate
from ..sweeps import Sweep, run_sweep
from ..sweeps import grid as sgrid
from . import margins as M
from .loop import operating_points
from .tracking import HORIZON, TOL, tail_start
from .tuning import recommend_omega

__all__ = ["Row", "rows", "recommendation", "scaled_omega", "run_row", "robustness", "random_errors",
           "random_robustness", "largest_ts", "roa_area", "run_all", "TARGET", "X0",
           "PERTURBATIONS", "SAMPLE_PERIODS", "N_RANDOM", "TS_GRID", "ROA_BOX", "ROA_GRID",
           "Comparison", "robust_set", "summary", "margins", "delay_runs"]

X0 = (0.4, 0.0, 5.4655)
# horizon, steady-state window and target: the one definition of a tracking run
# (maglev_sym/analysis/tracking.py, shared with the sweeps)
T_FINAL, DT, TAIL_START = HORIZON["sine"], 1e-3, tail_start("sine")
TARGET = TOL
U_MAX = 30.0
PERTURBATIONS = [(name, sign * 0.05) for name in ("Ce", "m", "R", "L") for sign in (1, -1)]
SAMPLE_PERIODS = (None, 1e-3, 2e-3, 5e-3)
#: the random model errors: N_RANDOM combinations of (Ce, m, R, L), each U(-5 %, 5 %)
N_RANDOM, RANDOM_SEED, RANDOM_NAMES, RANDOM_SPAN = 200, 20261216, ("Ce", "m", "R", "L"), 0.05
#: zero-order-hold periods scanned for the largest working Ts, s
TS_GRID = tuple(v * 1e-3 for v in (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 15, 20, 25, 30, 40, 50))
#: the region-of-attraction box: x1(0) in [-1, 1.5] rad, x3(0) in [0, 14] A (as make sweeps)
ROA_BOX = ((-1.0, 1.5), (0.0, 14.0))
#: grid of the region of attraction: default (make demo) and --full
ROA_GRID, ROA_GRID_FULL = (41, 29), (81, 57)
#: the status of a run whose beam went through the zero air gap (sin x1 <= 0)
CROSSED = "crossed sin x1 = 0"


@dataclass(frozen=True)
class Row:
    """One compared controller: label, registered name, extra ``simulate`` keywords."""

    label: str
    controller: str
    kwargs: tuple = ()
    note: str = ""

    def simulate(self, **kw):
        return simulate(self.controller, "sine", x0=X0, t_final=T_FINAL, dt=DT,
                        **dict(self.kwargs), **kw)

    @property
    def omega(self) -> float | None:
        """The omega this row overrides (None: the controller's default gains)."""
        return dict(self.kwargs).get("omega")

    @property
    def gains(self):
        """The gain dataclass this row runs (the controller's defaults with its overrides)."""
        kw = dict(self.kwargs)
        if "gains" in kw:
            return kw["gains"]
        g = controllers()[self.controller].gains_for(default_plant())
        return g.replace(omega=float(kw["omega"])) if "omega" in kw else g

    @property
    def gain_overrides(self) -> dict:
        """``{gain name: value}`` this row sets (an ``omega``, or every field of its
        ``gains``); empty for the controller's default gains."""
        kw = dict(self.kwargs)
        if "gains" in kw:
            g = kw["gains"]
            return {f: float(getattr(g, f)) for f in g.__dataclass_fields__}
        return {"omega": float(kw["omega"])} if "omega" in kw else {}


@cache
def recommendation():
    """:func:`maglev_sym.analysis.tuning.recommend_omega` from the paper's x0, computed once per
    process (the demo's omega section and the scaled row share it)."""
    return recommend_omega(SECTION4["x0_rest_to_rest"])


def scaled_omega() -> float:
    """The omega of the scaled nested controller: the rig rule of
    :func:`maglev_sym.analysis.tuning.recommend_omega` from the paper's x0 (docs/REPRODUCTION.md)."""
    w = recommendation().omega
    if w is None:
        raise RuntimeError("recommend_omega found no omega: no scaled nested row")
    return float(w)


def rows(omega: float | None = None) -> tuple[Row, ...]:
    """Every registered controller with its default gains; after ``nested`` the scaled
    nested controller at ``omega`` (default :func:`scaled_omega`), after
    ``super_twisting`` the super-twisting gains of the same bandwidth
    (:func:`maglev_sym.controllers.super_twisting.gains_for_bandwidth`)."""
    out = []
    for name, c in controllers().items():
        out.append(Row(name, name, (), c.title))
        if name == "nested":
            w = scaled_omega() if omega is None else float(omega)
            out.append(Row(f"nested, scaled (omega = {w:g})", "nested", (("omega", w),),
                           "the nested law (16) time-scaled by the rig rule of tuning.py"))
        if name == "super_twisting":
            w = scaled_omega() if omega is None else float(omega)
            g = c.gains_dataclass(*gains_for_bandwidth(w))
            out.append(Row(f"super_twisting, scaled (omega = {w:g})", name, (("gains", g),),
                           "the super-twisting rule at the scaled nested row's bandwidth"))
    return tuple(out)


def __getattr__(name):  # ROWS is computed on first use (it needs the rig rule's omega)
    if name == "ROWS":
        return rows()
    raise AttributeError(name)


def tail_rms(res) -> float:
    """RMS of x1 - x1* over the last period (t >= 8 s); nan unless the run completed."""
    if not res.completed:
        return math.nan
    tail = res.t >= TAIL_START - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


def first_gap_crossing(x1) -> int | None:
    """Index of the first logged angle with sin x1 <= 0 (the beam went through the zero
    air gap, at x1 = 0 or, swinging over, at x1 = pi), or None."""
    off = np.flatnonzero(np.sin(np.asarray(x1, dtype=float)) <= 0.0)
    return int(off[0]) if off.size else None


def run_row(row: Row, keep: bool = True, **kw) -> dict:
    """Metrics of one run: status, t_stop, tail RMS, peak |u|, energy (None if it failed);
    ``keep``: also the :class:`SimulationResult` under ``"result"``."""
    res = row.simulate(**kw)
    # a run whose beam angle leaves (0, pi) went through the zero air gap:
    # the fixed-step simulator can step over that singularity (issue 13, item 6), so such a
    # "completed" run is reported as a failure, without metrics
    k = first_gap_crossing(res.x[:, 0])
    crossed = k is not None
    ok = res.completed and not crossed
    out = {"status": res.status if not crossed else CROSSED,
           "t_stop": res.t_stop if not crossed else float(res.t[k]),
           "tail_rms": tail_rms(res) if ok else None,
           "peak_u": res.metrics["max_abs_u"] if ok else None,
           "energy": res.metrics["energy"] if ok else None}
    if keep:
        out["result"] = res
    return out


def _pmap(fn, items, workers: int | None):
    """``[fn(i) for i in items]`` on a thread pool of ``workers`` (default: all cores)."""
    items = list(items)
    n = workers or os.cpu_count() or 1
    if n <= 1 or len(items) <= 1:
        return [fn(i) for i in items]
    with ThreadPoolExecutor(max_workers=n) as pool:
        return list(pool.map(fn, items))


def _model(errors: dict) -> PlantParams:
    return PlantParams().perturbed(**errors)


def robustness(row: Row, workers: int | None = 1) -> dict:
    """Tail RMS of every (perturbation, Ts) case, with |u| <= 30 V:
    ``{(name, rel, Ts): metrics}`` (``("none", 0.0, Ts)``: the exact model)."""
    keys = [(name, rel, ts) for ts in SAMPLE_PERIODS
            for name, rel in [("none", 0.0)] + PERTURBATIONS]

    def one(key):
        name, rel, ts = key
        return run_row(row, False, controller_params=_model({} if name == "none" else
                                                             {name: rel}),
                       sample_period=ts, u_max=U_MAX)

    return dict(zip(keys, _pmap(one, keys, workers)))


def random_errors(n: int = N_RANDOM, seed: int = RANDOM_SEED) -> np.ndarray:
    """(n, 4) relative model errors of (Ce, m, R, L), each uniform in [-5 %, 5 %] (seeded).

    Raises
    ------
    ValueError
        If ``n`` is negative.
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 0:
        raise ValueError(f"the number of random combinations must be an integer >= 0, got {n!r}")
    return np.random.default_rng(seed).uniform(-RANDOM_SPAN, RANDOM_SPAN, (int(n), 4))


def random_robustness(row: Row, errors: np.ndarray, workers: int | None = 1) -> dict:
    """``{Ts: [metrics of each combination]}``: all four model errors at once, |u| <= 30 V."""
    keys = [(ts, tuple(map(float, e))) for ts in SAMPLE_PERIODS for e in errors]

    def one(key):
        ts, e = key
        return run_row(row, False, controller_params=_model(dict(zip(RANDOM_NAMES, e))),
                       sample_period=ts, u_max=U_MAX)

    got = _pmap(one, keys, workers)
    n = len(errors)
    return {ts: got[i * n:(i + 1) * n] for i, ts in enumerate(SAMPLE_PERIODS)}


def largest_ts(row: Row, workers: int | None = 1, tol: float = TARGET) -> dict:
    """The ZOH scan with the exact model and |u| <= 30 V: ``{"runs": {Ts: metrics},
    "largest": Ts or 0.0 (only continuous works) or None (not even continuous)}``."""
    grid = (None,) + TS_GRID
    got = _pmap(lambda ts: run_row(row, False, sample_period=ts, u_max=U_MAX), grid, workers)
    ok = [g["tail_rms"] is not None and g["tail_rms"] < tol for g in got]
    largest = None
    if ok[0]:
        k = 0
        while k + 1 < len(grid) and ok[k + 1]:
            k += 1
        largest = 0.0 if k == 0 else grid[k]
    return {"runs": dict(zip(grid, got)), "largest": largest}


def margins(row: Row) -> list:
    """:func:`maglev_sym.analysis.margins.entry` of ``row``'s loop at each operating point
    of the beam balance (the sine's centre 0.4 rad and its extremes 0.3, 0.5 rad)."""
    return [M.entry(row.controller, None, pt, row.gains) for pt in operating_points()]


def delay_runs(row: Row) -> dict:
    """``{delay: run_row}``: the firmware loop, ZOH 5 ms, abs(u) <= 30 V, with and without
    one sample of measurement delay (:data:`maglev_sym.analysis.margins.DELAY_SETTING`)."""
    return {d: run_row(row, False, **M.delay_kwargs(d)) for d in M.DELAYS}


def roa_area(rows_: tuple[Row, ...], grid: tuple[int, int] = ROA_GRID,
             workers: int | None = None) -> dict:
    """Region of attraction of each row over :data:`ROA_BOX` (x2(0) = 0, sine, 16 s,
    continuous time, exact model, no voltage limit): ``{label: {"ok": (n1, n3) bool,
    "area": rad A, "x1", "x3"}}``; a grid point tracks if the run completes and its RMS
    e over the last period (8 s) is below the target.  One sweep per row, on the C batch
    simulator (``maglev_simulate_batch``)."""
    n1, n3 = grid
    (a1, b1), (a3, b3) = ROA_BOX
    x1, x3 = np.linspace(a1, b1, n1), np.linspace(a3, b3, n3)
    cell = (b1 - a1) / (n1 - 1) * (b3 - a3) / (n3 - 1)
    out = {}
    for row in rows_:
        axes = {"x1_0": sgrid(a1, b1, n1), "x3_0": sgrid(a3, b3, n3)}
        axes.update({f"gain.{k}": v for k, v in row.gain_overrides.items()})
        sw = Sweep(controller=row.controller, reference="sine", t_final=T_FINAL, dt=DT,
                   tail=T_FINAL - TAIL_START, tol=TARGET, axes=axes)
        res = run_sweep(sw, backend="local", workers=workers, progress=False)
        if res.interrupted:  # Ctrl-C or SIGTERM: the caller's clean stop
            raise interruption(res.stop_signal)
        t = res.table
        ok = ((t["status"] == 0) & (t["tail_rms_error"] < TARGET)).reshape(n1, n3)
        out[row.label] = {"ok": ok, "area": float(ok.sum() * cell), "x1": x1, "x3": x3}
    return out


@dataclass
class Comparison:
    """Everything the report needs (see :func:`run_all`)."""

    rows: tuple
    nominal: dict  # label -> run_row (with "result")
    robust: dict  # label -> robustness()
    rand: dict  # label -> random_robustness()
    errors: np.ndarray
    ts: dict  # label -> largest_ts()
    roa: dict  # label -> roa_area() entry
    roa_grid: tuple
    elapsed: dict
    workers: int
    margins: dict = field(default_factory=dict)  # label -> margins()
    delay: dict = field(default_factory=dict)  # label -> delay_runs()


def run_all(n_random: int = N_RANDOM, roa_grid: tuple[int, int] = ROA_GRID,
            workers: int | None = None, progress=print) -> Comparison:
    """Every run of the comparison (the order of the runs does not change a result)."""
    n_work = workers or os.cpu_count() or 1
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    rs = rows()
    progress(f"compare: {len(rs)} controllers ({', '.join(r.label for r in rs)}), "
             f"{n_work} threads")
    nominal = dict(zip([r.label for r in rs], _pmap(run_row, rs, n_work)))
    robust = {r.label: robustness(r, n_work) for r in rs}
    ts = {r.label: largest_ts(r, n_work) for r in rs}
    t1 = time.perf_counter()
    progress(f"compare: nominal, one at a time and Ts scan {t1 - t0:.1f} s")
    errors = random_errors(n_random)
    rand = {r.label: random_robustness(r, errors, n_work) for r in rs}
    t2 = time.perf_counter()
    progress(f"compare: {len(errors)} random combinations {t2 - t1:.1f} s")
    roa = roa_area(rs, roa_grid, n_work)
    t3 = time.perf_counter()
    progress(f"compare: region of attraction ({roa_grid[0]} x {roa_grid[1]}) {t3 - t2:.1f} s")
    marg = {r.label: margins(r) for r in rs}
    delay = {r.label: delay_runs(r) for r in rs}  # the firmware loop: one run at a time
    t4 = time.perf_counter()
    progress(f"compare: margins and one sample of delay {t4 - t3:.1f} s")
    return Comparison(rs, nominal, robust, rand, errors, ts, roa, tuple(roa_grid),
                      {"one_at_a_time": t1 - t0, "random": t2 - t1, "roa": t3 - t2,
                       "margins": t4 - t3, "total": t4 - t0,
                       "load": (load0, os.getloadavg()[0])}, n_work, marg, delay)


def robust_set(c, label: str) -> list[dict]:
    """The +-5 % set of one row: the 8 one-at-a-time errors and the random combinations,
    at every sample period (continuous and each ZOH), |u| <= 30 V."""
    rb = c.robust[label]
    one = [v for (n, _, _), v in rb.items() if n != "none"]
    return one + [r for ts in SAMPLE_PERIODS for r in c.rand[label][ts]]


def summary(c) -> dict:
    """Per row: the numbers of the comparison table."""
    out = {}
    for row in c.rows:
        nom = c.nominal[row.label]
        s = robust_set(c, row.label)
        tails = [r["tail_rms"] for r in s if r["tail_rms"] is not None]
        out[row.label] = {
            "tail_rms": nom["tail_rms"], "peak_u": nom["peak_u"], "energy": nom["energy"],
            "status": nom["status"], "roa": c.roa[row.label]["area"],
            "n_set": len(s), "n_failed": len(s) - len(tails),
            "worst": max(tails) if tails else None,
            "meets": sum(t < TARGET for t in tails),
            "ts": c.ts[row.label]["largest"]}
    return out
