"""Gain selection for the time-scaled nested controller: the smallest working omega."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .parameters import NestedGains
from .simulation import SimulationResult, simulate

__all__ = ["OmegaChoice", "smallest_omega"]


@dataclass
class OmegaChoice:
    """Result of :func:`smallest_omega`."""

    omega: float | None
    result: SimulationResult | None
    tried: list[tuple[float, str, float]]  # (omega, status, final error)


def _works(res: SimulationResult, tol: float) -> bool:
    return res.completed and res.metrics["final_error"] < tol


def smallest_omega(reference: str = "bezier", x0=(-0.1, 0.0, 0.5), t_final: float = 10.0,
                   u_max: float | None = None, tol: float = 1e-3, omega_max: float = 20.0,
                   resolution: float = 0.01, gains: NestedGains | None = None,
                   dt: float = 1e-3, sample_period: float | None = None, **kwargs) -> OmegaChoice:
    """Smallest omega in [1, omega_max] for which the run completes with final |e| < tol.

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

    Returns
    -------
    OmegaChoice
        ``omega=None`` if no omega up to ``omega_max`` works.
    """
    if not (tol > 0 and omega_max >= 1 and resolution > 0):
        raise ValueError("need tol > 0, omega_max >= 1 and resolution > 0")
    base = gains or NestedGains()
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
        if _works(res, tol):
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
        if _works(res, tol):
            hi, hi_res = mid, res
        else:
            lo = mid
    return OmegaChoice(hi, hi_res, tried)
