"""Expansion: a :class:`~.definition.Sweep` -> its run table (one row per run, every input explicit)."""

from __future__ import annotations

import math
import zlib

import numpy as np

from ..controllers import controllers
from ..references import REFERENCES
from ..runtime.parameters import PAPER_PLANT
from ..spec.vectors import REL_TOL
from .definition import (
    AXIS_NAMES,
    GAIN_DEFAULTS,
    GAIN_NAMES,
    PAPER_X0,
    PLANT_NAMES,
    REF_DEFAULTS,
    REF_NAMES,
    STATE_NAMES,
    Sweep,
)
from .sizing import check_memory

__all__ = ["expand"]


def _rng(seed: int, name: str) -> np.random.Generator:
    """Stream of one random axis: depends on the seed and the axis name only."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def expand(sweep: Sweep) -> dict:
    """The run table of ``sweep``: ``{column: array}``, one row per run, inputs only.

    Deterministic (grid in C order over controller, reference, then the grid axes in
    the canonical order :data:`AXIS_NAMES`; random axes drawn from per-axis seeded
    generators).  Every value is checked here, before any simulation.

    Raises
    ------
    ValueError
        A table too large for the available memory, a perturbation that makes a
        parameter non-positive, gains that violate the
        stability conditions, a sample period that is not a multiple of dt, ...
    """
    check_memory(sweep)  # before anything is allocated (MAX_RUNS is checked by Sweep)
    n = sweep.n_runs
    cols, given = _grid_and_draws(sweep)
    _initial_state(sweep, given, cols)
    _plant_errors(sweep, given, cols)
    _gains(sweep, given, cols)
    _reference_parameters(sweep, given, cols)
    _sampling_and_limit(sweep, given, cols, n)
    order = ("run", "sample", "controller", "reference") + tuple(
        c for c in AXIS_NAMES if c in cols)
    return {c: cols[c] for c in order}


def _grid_and_draws(sweep: Sweep) -> tuple[dict, dict]:
    """``(cols, given)``: the run, sample, controller and reference columns, and the value
    of every other axis at each run (grid axes in C order, random axes drawn)."""
    n = sweep.n_runs
    grid_names = ["controller", "reference"] + [k for k, (kind, _) in sweep._axes.items()
                                                if kind == "values"]
    grid_vals = [np.array(sweep.controller), np.array(sweep.reference)] + [
        np.array(p, dtype=float) for kind, p in sweep._axes.values() if kind == "values"]
    n_grid = math.prod(sweep.grid_shape)
    idx = np.unravel_index(np.arange(n_grid), sweep.grid_shape)
    cols = {"run": np.arange(n, dtype=np.int64),
            "sample": np.tile(np.arange(sweep.samples, dtype=np.int64), n_grid)}
    given = {name: np.repeat(v[i], sweep.samples) for name, v, i in zip(grid_names, grid_vals, idx)}
    for name in sweep.random_axes:
        kind, (a, b) = sweep._axes[name]
        g = _rng(sweep.seed, name)
        given[name] = g.uniform(a, b, n) if kind == "uniform" else g.normal(a, b, n)
    cols["controller"], cols["reference"] = given.pop("controller"), given.pop("reference")
    return cols, given


def _initial_state(sweep: Sweep, given: dict, cols: dict) -> None:
    """The columns x1_0, x2_0, x3_0 (``"equilibrium"``: the equilibrium current of x1_0)."""
    n = sweep.n_runs
    cols["x1_0"] = given.get("x1_0", np.full(n, PAPER_X0[0]))
    cols["x2_0"] = given.get("x2_0", np.full(n, PAPER_X0[1]))
    if sweep._axes.get("x3_0", ("",))[0] == "equilibrium":
        x1 = cols["x1_0"]
        bad = np.flatnonzero(np.cos(x1) < 0)
        if bad.size:
            raise ValueError(f"x3_0 = 'equilibrium': no equilibrium current at x1_0 = "
                             f"{float(x1[bad[0]]):g} (cos x1 < 0; {bad.size} of {n} runs)")
        cols["x3_0"] = np.abs(np.sin(x1)) * np.sqrt(
            PAPER_PLANT.alpha2 * np.cos(x1) / PAPER_PLANT.alpha1)
    else:
        cols["x3_0"] = given.get("x3_0", np.full(n, PAPER_X0[2]))
    for s in STATE_NAMES:
        cols[s] = np.asarray(cols[s], dtype=float)


def _plant_errors(sweep: Sweep, given: dict, cols: dict) -> None:
    """The relative plant errors ``plant.<p>``, each keeping the parameter > 0."""
    n = sweep.n_runs
    nominal = PAPER_PLANT.as_array()
    for j, p in enumerate(PLANT_NAMES):
        d = np.asarray(given.get(f"plant.{p}", np.zeros(n)), dtype=float)
        value = nominal[j] * (1.0 + d)
        bad = np.flatnonzero(~(value > 0) | ~np.isfinite(value))
        if bad.size:
            i = bad[0]
            raise ValueError(
                f"axis 'plant.{p}': relative perturbation {float(d[i]):g} makes {p} = {float(value[i]):g} "
                f"(nominal {float(nominal[j]):g}) non-positive in {bad.size} of {n} runs; a physical "
                "parameter must stay > 0, i.e. perturbations must be > -1"
                + (" (reduce the standard deviation of the normal draw)"
                   if sweep._axes[f"plant.{p}"][0] == "normal" else ""))
        cols[f"plant.{p}"] = d


def _gains(sweep: Sweep, given: dict, cols: dict) -> None:
    """The gain columns ``gain.<g>`` (NaN where not a gain of the row's controller),
    checked against each controller's declared gain vector."""
    n, ctrl = sweep.n_runs, cols["controller"]
    for c in sweep.controller:
        rows = ctrl == c
        gvals = {}
        fields = controllers()[c].gains.fields
        for g_name, default, fld in zip(GAIN_NAMES[c], GAIN_DEFAULTS[c].as_array(), fields):
            col = cols.setdefault(f"gain.{g_name}", np.full(n, np.nan))
            v = np.asarray(given.get(f"gain.{g_name}", np.full(n, default)), dtype=float)
            col[rows] = v[rows]
            gvals[g_name] = v[rows]
            # finite always; > 0 only where the field is declared positive (an LQR gain
            # may be negative)
            bad = np.flatnonzero(~np.isfinite(gvals[g_name])
                                 | ((~(gvals[g_name] > 0)) if fld.positive else False))
            if bad.size:
                need = "finite and > 0" if fld.positive else "finite"
                raise ValueError(f"axis 'gain.{g_name}': {c} gains must be {need}, got "
                                 f"{float(gvals[g_name][bad[0]]):g} ({bad.size} runs)")
        # the declared constraints of the gain vector, vectorised (positivity is checked above)
        gmat = np.column_stack([gvals[g] for g in GAIN_NAMES[c]])
        for con, bad_rows in controllers()[c].gains.violations(gmat):
            bad = np.flatnonzero(bad_rows)
            if bad.size:
                i = bad[0]
                shown = ", ".join(f"{g} = {float(gvals[g][i]):g}" for g in GAIN_NAMES[c])
                raise ValueError(f"{c} gains {shown} violate {con.relation.subs(REL_TOL, 0)} "
                                 f"({con.reason}; {bad.size} runs)")


def _reference_parameters(sweep: Sweep, given: dict, cols: dict) -> None:
    """The columns ``ref.<q>`` (NaN where not a parameter of the row's reference), checked
    against each reference's declared vector."""
    n, ref = sweep.n_runs, cols["reference"]
    for r in sweep.reference:
        rows = ref == r
        for r_name, default in zip(REF_NAMES[r], REF_DEFAULTS[r].as_array()):
            col = cols.setdefault(f"ref.{r_name}", np.full(n, np.nan))
            v = np.asarray(given.get(f"ref.{r_name}", np.full(n, default)), dtype=float)
            col[rows] = v[rows]
        # the declared constraints of the reference vector, vectorised
        rmat = np.column_stack([cols[f"ref.{q}"][rows] for q in REF_NAMES[r]])
        for con, bad_rows in REFERENCES[r].vector.violations(rmat):
            bad = np.flatnonzero(bad_rows)
            if bad.size:
                shown = ", ".join(f"{q} = {float(v):g}" for q, v in zip(REF_NAMES[r], rmat[bad[0]]))
                raise ValueError(f"{r} reference: {shown} violate "
                                 f"{con.relation.subs(REL_TOL, 0)} ({con.reason}; "
                                 f"{bad.size} runs)")


def _sampling_and_limit(sweep: Sweep, given: dict, cols: dict, n: int) -> None:
    """The columns Ts (0 or a multiple of dt) and u_max (> 0, inf: none)."""
    Ts = np.asarray(given.get("Ts", np.zeros(n)), dtype=float)
    for v in np.unique(Ts):
        if v < 0:
            raise ValueError(f"axis 'Ts': the sample period must be >= 0 (0 = continuous), "
                             f"got {float(v):g}")
        if v > sweep.t_final * (1 + 1e-12):  # as simulate(): also keeps the hold in a C long
            raise ValueError(f"axis 'Ts': sample period {float(v):g} s is longer than the run "
                             f"(t_final = {sweep.t_final:g} s): the first input would be held "
                             "throughout")
        k = round(v / sweep.dt)
        if v > 0 and (k < 1 or abs(k * sweep.dt - v) > 1e-9 * v):
            raise ValueError(f"axis 'Ts': sample period {float(v):g} s is not a multiple of dt = "
                             f"{float(sweep.dt):g} s (the zero-order hold holds for k*dt)")
    cols["Ts"] = Ts
    u_max = np.asarray(given.get("u_max", np.full(n, np.inf)), dtype=float)
    bad = np.flatnonzero(~(u_max > 0))
    if bad.size:
        raise ValueError(f"axis 'u_max': the voltage limit must be > 0 (or none), got "
                         f"{float(u_max[bad[0]]):g} ({bad.size} runs)")
    cols["u_max"] = u_max
