"""Where from the controllers track: the region of attraction over (x1(0), x3(0)) on the
sinusoid, its mirror check and its line along the equilibrium current, and the x3(0)
intervals that work at two angles (the critical current).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..sweeps import grid, values
from ..symbolic.equilibrium import equilibrium_current
from .sweeps import (
    MERGE,
    PAPER_CONTROLLERS,
    TOL_STRICT,
    SweepRunner,
    bridged,
    classify,
    intervals,
    sweep_of,
    swept_controllers,
)
from .tracking import tracks_table

__all__ = ["RegionOfAttraction", "region_of_attraction", "CriticalCurrent", "critical_current"]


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
    ok = tracks_table(t, TOL_STRICT).reshape(nc, n1, n3)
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
    eq_ok = tracks_table(eq, TOL_STRICT).reshape(nc, ne)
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
        ok = tracks_table(t, TOL_STRICT).reshape(len(ctrl), nc)
        out = t["outcome"].reshape(len(ctrl), nc)
        gaps = [bridged(ok[k], out[k]) for k in k_all]
        out_rows.append((a, hi, equilibrium_current(a),
                         [intervals(x3, ok[k], MERGE) for k in k_all], hi / (nc - 1), gaps))
    return CriticalCurrent(nc, out_rows, ctrl)
