"""Gain selection for the time-scaled nested controller: the smallest working omega."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..paper.printed import SECTION4
from ..runtime.parameters import NestedGains
from ..runtime.simulation import SimulationResult, simulate
from .tracking import tracks_at_end

__all__ = ["OmegaChoice", "smallest_omega", "completes", "tracks", "clear_of_singular_set",
           "OmegaCheck", "OmegaRecommendation", "recommend_omega",
           "OMEGA_CRITERIA"]


@dataclass
class OmegaChoice:
    """Result of :func:`smallest_omega`."""

    omega: float | None
    result: SimulationResult | None
    tried: list[tuple[float, str, float]]  # (omega, status, final error)


def completes(res: SimulationResult) -> bool:
    """Admissibility: the run reaches t_final without leaving the controller's domain."""
    return res.completed


def tracks(tol: float) -> Callable[[SimulationResult], bool]:
    """Tolerance: the run completes with final |e| < ``tol``
    (:func:`maglev_sym.analysis.tracking.tracks_at_end`)."""
    return lambda res: tracks_at_end(res, tol)


def clear_of_singular_set(res: SimulationResult) -> bool:
    """The run tracks without going round the singular set.

    It completes; sin x1 changes sign no more often than the start and the reference's
    end require (0 or 1 crossing of the zero air gap); and cos x1 > 0 throughout, i.e. the
    beam stays where an equilibrium current exists (|x1| < pi/2 on this branch) instead of
    swinging past it.
    """
    if not res.completed or len(res.t) < 2:
        return False
    s = np.sin(res.x[:, 0])
    crossings = int(np.count_nonzero(np.signbit(s[1:]) != np.signbit(s[:-1])))
    needed = int(np.signbit(np.sin(res.x[0, 0])) != np.signbit(np.sin(res.x1_ref[-1])))
    return crossings <= needed and bool(np.all(np.cos(res.x[:, 0]) > 0))


#: the three omega thresholds reported separately: name -> criterion factory of ``tol``
OMEGA_CRITERIA = {
    "admissible": lambda tol: completes,
    "within tolerance": tracks,
    "clear of the singular set": lambda tol: (lambda r: tracks(tol)(r) and clear_of_singular_set(r)),
}


def smallest_omega(reference: str = "bezier", x0=SECTION4["x0_rest_to_rest"],
                   t_final: float = 10.0,
                   u_max: float | None = None, tol: float = 1e-3, omega_max: float = 20.0,
                   resolution: float = 0.01, gains: NestedGains | None = None,
                   dt: float = 1e-3, sample_period: float | None = None,
                   works: Callable[[SimulationResult], bool] | None = None,
                   **kwargs) -> OmegaChoice:
    """Smallest omega in [1, omega_max] for which the run works (default: final |e| < tol).

    A coarse geometric scan finds the first working omega; bisection then narrows
    the bracket [last failing, first working] to ``resolution``.  This assumes a
    single failure-to-success transition inside the bracket (reported values are
    always from an actual successful run).

    Parameters
    ----------
    reference, x0, t_final, u_max, dt, sample_period
        The scenario, as in :func:`maglev_sym.simulate`.
    tol : float
        Final tracking error required, rad.
    omega_max : float
        Largest bandwidth tried.
    resolution : float
        Width of the final bisection bracket.
    works : callable, optional
        ``works(result) -> bool``; default :func:`tracks` ``(tol)``. See
        :data:`OMEGA_CRITERIA` for the admissibility and singular-set criteria.

    Returns
    -------
    OmegaChoice
        ``omega=None`` if no omega up to ``omega_max`` works.
    """
    if not (tol > 0 and omega_max >= 1 and resolution > 0):
        raise ValueError("need tol > 0, omega_max >= 1 and resolution > 0")
    base = gains or NestedGains()
    works = works or tracks(tol)
    tried = []

    def run(w):
        g = NestedGains(base.K, base.alpha, base.beta, w)
        res = simulate("nested", reference, x0, t_final=t_final, dt=dt, gains=g, u_max=u_max,
                       sample_period=sample_period, **kwargs)
        tried.append((w, res.status, res.metrics["final_error"]))
        return res

    lo, hi, hi_res = None, None, None
    n = max(2, int(math.ceil(math.log(omega_max) / math.log(1.25))) + 1)
    for k in range(n):
        w = min(omega_max, 1.25**k)
        res = run(w)
        if works(res):
            hi, hi_res = w, res
            break
        lo = w
    if hi is None:
        return OmegaChoice(None, None, tried)
    if lo is None:
        return OmegaChoice(hi, hi_res, tried)
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        res = run(mid)
        if works(res):
            hi, hi_res = mid, res
        else:
            lo = mid
    return OmegaChoice(hi, hi_res, tried)


@dataclass
class OmegaCheck:
    """One omega of :func:`recommend_omega`: what each requirement measured."""

    omega: float
    final_error: dict  # reference -> continuous-time final |e| (nan if stopped)
    peak_u: dict  # reference -> continuous-time max |u|, V
    fall: dict  # reference -> how far the beam went below min(x1(0), reference), rad
    sampled: dict  # (reference, Ts) -> final |e| with |u| <= u_max under a ZOH (nan if stopped)
    ok: bool


@dataclass
class OmegaRecommendation:
    """Result of :func:`recommend_omega`."""

    omega: float | None
    checks: list[OmegaCheck]
    requirements: str


#: omegas tried by :func:`recommend_omega`
OMEGA_GRID = tuple(float(w) for w in np.arange(1.0, 10.01, 0.5))


def recommend_omega(x0=SECTION4["x0_rest_to_rest"], grid=OMEGA_GRID,
                    references=(("bezier", 10.0), ("sine", 16.0)), tol: float = 1e-3,
                    u_max: float = 30.0, max_fall: float = 0.05,
                    sample_periods=(1e-3, 2e-3, 5e-3)) -> OmegaRecommendation:
    """The smallest omega of ``grid`` that a real rig could use, from the paper's x0.

    Requirements, for every reference: continuous-time control tracks (final |e| < tol)
    with peak |u| <= u_max (the limit never needed); the beam goes at most ``max_fall``
    rad below both its start and the reference (no swing towards the singular set); and
    under a zero-order hold at each of ``sample_periods`` with |u| <= u_max it still
    tracks to ``tol``.  The grid is scanned in full because sampled-data success is not
    monotonic in omega.

    Raises
    ------
    ValueError
        For an empty or non-positive grid, tol <= 0, u_max <= 0, max_fall < 0 or a
        non-positive sample period.
    """
    grid = tuple(float(w) for w in grid)
    if not grid or not all(math.isfinite(w) and w > 0 for w in grid):
        raise ValueError(f"grid must be a non-empty sequence of omegas > 0, got {grid!r}")
    if not (tol > 0 and u_max > 0 and max_fall >= 0):
        raise ValueError(f"need tol > 0, u_max > 0 and max_fall >= 0, got tol={tol!r}, "
                         f"u_max={u_max!r}, max_fall={max_fall!r}")
    if not all(Ts > 0 for Ts in sample_periods):
        raise ValueError(f"sample periods must be > 0 s, got {tuple(sample_periods)!r}")
    checks = []
    for w in grid:
        fe, pu, fall, sampled = {}, {}, {}, {}
        for ref, tf in references:
            r = simulate("nested", ref, x0, t_final=tf, omega=float(w))
            fe[ref] = r.metrics["final_error"] if r.completed else math.nan
            pu[ref] = r.metrics["max_abs_u"] if r.completed else math.nan
            low = min(x0[0], float(np.min(r.x1_ref))) if len(r.t) else x0[0]
            fall[ref] = float(low - np.min(r.x[:, 0])) if r.completed else math.nan
            for Ts in sample_periods:
                z = simulate("nested", ref, x0, t_final=tf, omega=float(w), sample_period=Ts,
                             u_max=u_max)
                sampled[(ref, Ts)] = z.metrics["final_error"] if z.completed else math.nan
        ok = (all(v < tol for v in fe.values()) and all(v <= u_max for v in pu.values())
              and all(v <= max_fall for v in fall.values())
              and all(v < tol for v in sampled.values()))
        checks.append(OmegaCheck(float(w), fe, pu, fall, sampled, ok))
    best = next((c.omega for c in checks if c.ok), None)
    req = (f"final abs(e) < {tol:g} rad in continuous time with peak abs(u) <= {u_max:g} V, "
           f"the beam at most {max_fall:g} rad below its start and the reference, and final "
           f"abs(e) < {tol:g} rad under a zero-order hold at Ts = "
           + ", ".join(f"{1e3 * t:g}" for t in sample_periods) + f" ms with abs(u) <= {u_max:g} V")
    return OmegaRecommendation(best, checks, req)
