"""The paper's experiments (Section 4): every scenario run on the generated C.

Scenarios use the paper's parameters, gains and initial conditions.  Variants that are
*not in the paper* (an initial current consistent with the initial angle, the
time-scaled controller) are labelled as such by the report that draws them
(:mod:`maglev_sym.reports.reproduction`); ``maglev-sym demo`` runs both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.tuning import OmegaChoice, smallest_omega
from ..paper.printed import SECTION4
from ..runtime.simulation import SimulationResult, simulate
from ..symbolic.equilibrium import equilibrium_current

__all__ = ["PAPER_X0", "T_BEZIER", "T_SINE", "TOL", "ZOH_PERIODS", "DT_SWEEP", "Experiments",
           "run_experiments", "settling_time", "overshoot", "chattering"]

PAPER_X0 = SECTION4["x0_rest_to_rest"]
T_BEZIER, T_SINE = 10.0, 16.0
TOL = 1e-3  # rad, "tracks": final |e| below this
#: the zero-order-hold periods of the sample-period sensitivity, s
ZOH_PERIODS = (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2)
#: the RK4 steps of the step-size check of the paper's rest-to-rest run, s
DT_SWEEP = (1e-3, 5e-4, 2.5e-4, 1e-4)


def settling_time(res: SimulationResult, band: float = 0.01) -> float:
    """First time after which |x1 - x1*| stays below ``band`` (inf if never)."""
    e = np.abs(res.x[:, 0] - res.x1_ref)
    if not res.completed or e[-1] >= band:
        return math.inf
    outside = np.flatnonzero(e >= band)
    return 0.0 if outside.size == 0 else float(res.t[min(outside[-1] + 1, len(e) - 1)])


def overshoot(res: SimulationResult, final: float, initial: float) -> float:
    """Overshoot of x1 past ``final`` in the direction of travel, rad (>= 0)."""
    s = 1.0 if final >= initial else -1.0
    return float(max(0.0, np.max(s * (res.x[:, 0] - final))))


def chattering(res: SimulationResult, t_from: float = 2.0) -> float:
    """Total variation of u per second after ``t_from`` (V/s): high for chattering."""
    m = res.t >= t_from
    if m.sum() < 2:
        return math.nan
    return float(np.sum(np.abs(np.diff(res.u[m]))) / (res.t[m][-1] - res.t[m][0]))


def _sim(controller, reference, x0, t_final, **kw):
    return simulate(controller, reference, x0, t_final=t_final, **kw)


@dataclass
class Experiments:
    """Every run of Section 4 and of its labelled variants.

    ``runs``: the named runs (``rr_*`` rest-to-rest, ``sn_*`` nested sine, ``sm_*``
    sliding mode, ``*_paper`` from the paper's x0, ``*_wp`` from the equilibrium current,
    ``rr_omega`` / ``sn_omega`` the smallest working omega, ``dt_sweep``); ``fig8_*``:
    ``(x1(0), result)`` from the paper's x3(0) and from the equilibrium current; ``zoh``:
    name -> one result per :data:`ZOH_PERIODS` entry.
    """

    runs: dict
    i_eq: float
    i_eq_sine: float
    x0_wp: tuple
    angles: list
    fig8_paper: list
    fig8_wp: list
    omega_rr: OmegaChoice
    omega_sn: OmegaChoice
    zoh: dict


def _fig8(angles) -> tuple[list, list]:
    """Fig. 8: the sine from each x1(0), from x3(0) = 0.5 A and from the equilibrium current."""
    paper, wp = [], []
    for a in angles:
        paper.append((a, _sim("nested", "sine", (a, 0.0, 0.5), T_SINE)))
        x3 = equilibrium_current(a) if a != 0 else 0.0
        wp.append((a, _sim("nested", "sine", (a, 0.0, x3), T_SINE)))
    return paper, wp


def _zoh(x0_wp, omega_sn) -> dict:
    """The sample-period sensitivity (zero-order hold), well-posed and paper starts."""
    zoh = {}
    for name, ctrl, x0, om in [("nested w=1, x3(0) equilibrium", "nested", x0_wp, 1.0),
                               (f"nested w={omega_sn.omega:.2f}, paper x0", "nested", PAPER_X0,
                                omega_sn.omega),
                               ("sliding, paper x0", "sliding", PAPER_X0, None)]:
        zoh[name] = [_sim(ctrl, "sine", x0, T_SINE, sample_period=Ts, omega=om)
                     for Ts in ZOH_PERIODS]
    return zoh


def run_experiments(progress=print) -> Experiments:
    """Run every scenario of Section 4 and its labelled variants (no file is written).

    Parameters
    ----------
    progress : callable
        Called with a line at the start of each stage.

    Returns
    -------
    Experiments
    """
    i_eq = equilibrium_current(-0.1)
    i_eq_sine = equilibrium_current(0.4)
    x0_wp = (-0.1, 0.0, i_eq)
    R = {}
    R["rr_paper"] = _sim("nested", "bezier", PAPER_X0, T_BEZIER)
    R["rr_wp"] = _sim("nested", "bezier", x0_wp, T_BEZIER)
    R["sn_paper"] = _sim("nested", "sine", PAPER_X0, T_SINE)
    R["sn_wp"] = _sim("nested", "sine", x0_wp, T_SINE)
    R["sn_wp04"] = _sim("nested", "sine", (0.4, 0.0, i_eq_sine), T_SINE)
    R["sm_paper"] = _sim("sliding", "sine", PAPER_X0, T_SINE)
    R["sm_wp"] = _sim("sliding", "sine", x0_wp, T_SINE)
    R["sm_rr_paper"] = _sim("sliding", "bezier", PAPER_X0, T_BEZIER)
    angles = [round(a, 2) for a in np.linspace(-0.5, 0.5, 11)]  # Fig. 8: x1(0) in [-0.5, 0.5]
    fig8_paper, fig8_wp = _fig8(angles)
    progress("== smallest working omega (time-scaled nested saturation) ==")
    omega_rr = smallest_omega("bezier", PAPER_X0, t_final=T_BEZIER, tol=TOL)
    omega_sn = smallest_omega("sine", PAPER_X0, t_final=T_SINE, tol=TOL)
    R["rr_omega"], R["sn_omega"] = omega_rr.result, omega_sn.result
    zoh = _zoh(x0_wp, omega_sn)
    R["dt_sweep"] = [(h, _sim("nested", "bezier", PAPER_X0, T_BEZIER, dt=h)) for h in DT_SWEEP]
    return Experiments(R, i_eq, i_eq_sine, x0_wp, angles, fig8_paper, fig8_wp, omega_rr,
                       omega_sn, zoh)
