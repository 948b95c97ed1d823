"""What "the run tracks" means, defined once for every study.

A run *tracks* if it completes its horizon and the RMS of x1 - x1* over the
steady-state window, the last :data:`TAIL` seconds, is below :data:`TOL`
(:func:`tracks_result`, :func:`tracks_table` for a sweep's table).  The paper's own
claims (Section 4: "tracked adequately") are read by the end state instead:
:func:`tracks_at_end` -- completed, with the final |x1 - x1*| below a tolerance; the
reproduction of Section 4, its readings and the omega thresholds use it.  The
region-of-attraction column of ``docs/CONTROLLERS.md`` (:func:`maglev_sym.analysis.compare.roa_area`),
the comparison's tail RMS error, and every map, robustness and sampled-data table of
``docs/SWEEPS.md`` (:mod:`maglev_sym.analysis.sweeps`) use these constants; nothing else
states a window.

* sine: horizon 16 s (two periods of the paper's 0.4 + 0.1 sin(pi t / 4)), window the
  last period, t in [8, 16] s (issue 13's target: "tail RMS error (last period)");
* bezier: horizon 10 s, window the rest phase after the transition, t in [7, 10] s.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TOL", "HORIZON", "TAIL", "tail_start", "window_text", "tail_rms", "tracks_result",
           "tracks_table", "tracks_at_end"]

#: tolerance on the steady-state RMS error of a run that tracks, rad
TOL = 1e-3
#: horizon of a run, s, per reference
HORIZON = {"sine": 16.0, "bezier": 10.0}
#: steady-state window, s: the last period of the sine, the rest phase of the Bezier run
TAIL = {"sine": 8.0, "bezier": 3.0}


def tail_start(reference: str) -> float:
    """Start of the steady-state window of ``reference``, s (ValueError if unknown)."""
    if reference not in TAIL:
        raise ValueError(f"reference must be one of {sorted(TAIL)}, got {reference!r}")
    return HORIZON[reference] - TAIL[reference]


def window_text(reference: str) -> str:
    """``"8-16 s"``: the window of ``reference`` for figure labels."""
    return f"{tail_start(reference):g}-{HORIZON[reference]:g} s"


def tail_rms(res, reference: str) -> float:
    """RMS of x1 - x1* of a :class:`~maglev_sym.runtime.simulation.SimulationResult` over the
    window of ``reference``; nan unless the run completed its horizon."""
    start = tail_start(reference)
    if not res.completed or res.t[-1] < HORIZON[reference] - 1e-9:
        return math.nan
    tail = res.t >= start - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


def tracks_result(reference: str, tol: float = TOL):
    """``works(res)``: the run of ``reference`` completed its horizon and its tail RMS
    error is below ``tol`` (the definition above, for :func:`maglev_sym.analysis.tuning.smallest_omega`)."""
    tail_start(reference)  # ValueError on an unknown reference, at once
    return lambda res: bool(tail_rms(res, reference) < tol)


def tracks_table(table: dict, tol: float) -> np.ndarray:
    """The rows of a sweep's run table that track: completed (status 0) with the tail RMS
    error (its ``tail_rms_error`` column, over the window above) below ``tol``."""
    return (table["status"] == 0) & (table["tail_rms_error"] < tol)


def tracks_at_end(res, tol: float = TOL) -> bool:
    """The paper's reading of "tracks": ``res`` (a SimulationResult, or None for a run that
    could not start) completed its horizon with final |x1 - x1*| below ``tol``."""
    return res is not None and bool(res.completed) and res.metrics["final_error"] < tol
