"""What the sweep analyses share: their sizes, the definition of a run that tracks, the
outcome classes, the sweep runner and the intervals of a 1-D scan.

The analyses themselves -- region of attraction and critical current
(:mod:`.attraction`), robustness to plant error (:mod:`.robustness`), sampled-data limits
(:mod:`.sampled_data`), the guaranteed voltage region (:mod:`.voltage_region`), throughput
(:mod:`.throughput`) -- each run their sweeps and return a dataclass of the results;
:mod:`maglev_sym.reports.sweeps` and :mod:`maglev_sym.reports.sweep_figures` render them
(``docs/SWEEPS.md``, ``figures/sweep_*.png``).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from ..controllers import controllers
from ..files.signals import interruption
from ..paper.printed import SECTION4
from ..sweeps import Sweep, run_sweep
from .tracking import HORIZON, TAIL, TOL, tracks_result
from .tuning import smallest_omega

PAPER_X0 = SECTION4["x0_rest_to_rest"]  # the paper's start, read literally

__all__ = ["SIZES", "TOL_STRICT", "TOL_LOOSE", "T_SINE", "T_BEZIER", "TAIL", "PLANT_ERR",
           "CLASSES", "MERGE", "PAPER_CONTROLLERS", "PAPER_X0", "swept_controllers",
           "SweepRunner", "classify", "sweep_of", "runs_of", "intervals", "bridged",
           "slug", "smallest_omegas"]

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


def slug(name: str) -> str:
    """A file-name stem of a configuration name.

    Parameters
    ----------
    name : str
        E.g. ``"nested, on reference"``.

    Returns
    -------
    str
        Its alphanumeric words joined by ``_``: ``"nested_on_reference"``.
    """
    return "_".join("".join(ch if ch.isalnum() else " " for ch in name).split())


def classify(outcome: np.ndarray) -> np.ndarray:
    """Outcomes, with every name outside :data:`CLASSES` mapped to ``other``."""
    o = np.asarray(outcome).astype(object)
    o[~np.isin(o, CLASSES)] = "other"
    return o.astype(str)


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
        if res.interrupted:  # Ctrl-C or SIGTERM: the caller's clean stop
            raise interruption(res.stop_signal)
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
