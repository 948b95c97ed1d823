"""Sampled-data limits: zero-order-hold period x voltage limit maps on both references,
the ends of their contiguous tracking ranges (:func:`limits_of`), and a full trajectory
at each sample-period limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.simulation import simulate
from ..sweeps import values
from ..symbolic.equilibrium import equilibrium_current
from .sweeps import (
    PAPER_X0,
    T_BEZIER,
    T_SINE,
    TAIL,
    TOL_LOOSE,
    TOL_STRICT,
    SweepRunner,
    slug,
    sweep_of,
    swept_controllers,
)

__all__ = ["SampledData", "limits_of", "sampled_data"]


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
                                        f"sampled_{slug(name)}_{ref}")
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
