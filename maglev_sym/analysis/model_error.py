"""A controller under the +-5 % model errors, and the bias its integral can cancel.

:func:`model_error_set` runs one row of :mod:`maglev_sym.analysis.compare` over that
module's whole robustness set (the exact model, the one-at-a-time errors and the seeded
random combinations, each in continuous time and under every zero-order hold of
``SAMPLE_PERIODS``, |u| <= 30 V) and summarises it per sample period; the reports of
docs/REPRODUCTION.md ("Omega") and docs/NESTED_INTEGRAL.md ("Measured") print it.

:func:`bias_cap`: the largest constant bias b of the acceleration channel (the plant's
F3 = x1'' differs from the controller's model by b, e2' = e3 + b) that the integral of
``nested_integral`` can cancel.  At the steady state e1 = e2 = 0, e3 = -b, so
zeta = (omega z, 0, 0, c) with c = -b / omega^2 and y = (omega z + c, c, c, c); v = 0
needs s3 = -c, i.e. (all saturations monotone, the outer two unsaturated there)
s1 = sat_gamma(y1) = -3 c: possible iff |b| <= gamma omega^2 / 3.  A larger bias has no
equilibrium: the inner saturation holds s1 at +-gamma and the tracking error grows.
:func:`jerk_cap` is the same for a constant bias of the jerk channel (e3' = v + d,
v = -omega^3 s1 at rest): |d| <= gamma omega^3.  tests/test_model_error.py checks both
against the declared law (:mod:`maglev_sym.controllers.nested_integral`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..runtime.bindings import load_library
from ..runtime.parameters import plant_params_class
from ..runtime.simulation import simulate
from ..symbolic.equilibrium import equilibrium_state
from .compare import (
    N_RANDOM,
    PERTURBATIONS,
    SAMPLE_PERIODS,
    TARGET,
    Row,
    random_errors,
    random_robustness,
    robustness,
)

__all__ = ["ModelErrorSet", "model_error_set", "n_runs", "bias_cap", "jerk_cap", "rest_bias",
           "error_at_cap", "bias_runs"]


def n_runs(n_random: int = N_RANDOM) -> int:
    """Runs of :func:`model_error_set`: per sample period the exact model, the
    one-at-a-time errors and ``n_random`` random combinations."""
    return len(SAMPLE_PERIODS) * (1 + len(PERTURBATIONS) + int(n_random))


@dataclass
class ModelErrorSet:
    """The +-5 % set of one row, per sample period ``Ts`` (None: continuous time).

    ``exact[Ts]``, ``one[Ts]`` = (worst tail RMS, its case "R -5 %"), ``random_worst[Ts]``
    and ``random_median[Ts]`` are tail RMS errors in rad (nan where no run completed);
    ``cases[(name, rel, Ts)]``: the tail RMS of each one-at-a-time error;
    ``meets``: runs with a model error below the target, of ``n_errors``; ``failed``:
    runs that stopped or crossed the gap, of ``n_runs``; ``peak_u``: the largest
    logged |u| over the completed runs, V."""

    label: str
    exact: dict
    one: dict
    cases: dict
    random_worst: dict
    random_median: dict
    n_runs: int
    n_errors: int
    failed: int
    meets: int
    peak_u: float

    @property
    def worst(self) -> float:
        """The worst tail RMS over the completed runs with a model error, rad (nan: none)."""
        vals = [v for v, _ in self.one.values()] + list(self.random_worst.values())
        return _nan_max([v for v in vals if not math.isnan(v)])


def _tails(runs) -> list[float]:
    return [r["tail_rms"] for r in runs if r["tail_rms"] is not None]


def _nan_max(vals) -> float:
    return max(vals) if vals else math.nan


def model_error_set(row: Row, n_random: int = N_RANDOM, workers: int | None = 1) -> ModelErrorSet:
    """Run ``row`` over the +-5 % set of :mod:`maglev_sym.analysis.compare` and summarise it."""
    rb = robustness(row, workers)
    rnd = random_robustness(row, random_errors(n_random), workers)
    exact, one, worst, median = {}, {}, {}, {}
    cases = {(n, rel, ts): math.nan if rb[(n, rel, ts)]["tail_rms"] is None
             else rb[(n, rel, ts)]["tail_rms"] for n, rel in PERTURBATIONS for ts in SAMPLE_PERIODS}
    for ts in SAMPLE_PERIODS:
        exact[ts] = _nan_max(_tails([rb[("none", 0.0, ts)]]))
        done = [(cases[(n, rel, ts)], f"{n} {100 * rel:+g} %") for n, rel in PERTURBATIONS
                if not math.isnan(cases[(n, rel, ts)])]
        one[ts] = max(done) if done else (math.nan, "none completed")
        t = _tails(rnd[ts])
        worst[ts] = _nan_max(t)
        median[ts] = float(np.median(t)) if t else math.nan
    with_error = [r for (n, _, _), r in rb.items() if n != "none"]
    with_error += [r for ts in SAMPLE_PERIODS for r in rnd[ts]]
    every = list(rb.values()) + [r for ts in SAMPLE_PERIODS for r in rnd[ts]]
    peaks = [r["peak_u"] for r in every if r["peak_u"] is not None]
    return ModelErrorSet(row.label, exact, one, cases, worst, median, len(every), len(with_error),
                         sum(r["tail_rms"] is None for r in every),
                         sum(t < TARGET for t in _tails(with_error)), _nan_max(peaks))


def bias_cap(gains) -> float:
    """gamma omega^2 / 3: the largest constant acceleration bias ``nested_integral`` with
    ``gains`` cancels (units of the flat output per s^2)."""
    return float(gains.gamma) * float(gains.omega) ** 2 / 3.0


def jerk_cap(gains) -> float:
    """gamma omega^3: the largest constant jerk-channel bias ``nested_integral`` cancels."""
    return float(gains.gamma) * float(gains.omega) ** 3


def rest_bias(plant, output: float, name: str, rel: float) -> float:
    """The acceleration bias b = F3(plant) - F3(model) at rest at the flat output
    ``output`` when the controller's model has ``name`` wrong by ``rel`` (0.05: +5 %):
    minus the model's F3 at the plant's equilibrium state (``flat_map`` of the C)."""
    params = plant_params_class(plant)()
    x = equilibrium_state(output, params, plant)
    model = params.perturbed(**{name: rel})
    return -float(load_library(plant=plant).call("flat_map", list(x), model.as_array())[2])


def error_at_cap(plant, output: float, name: str, cap: float, largest: float = 0.5) -> float:
    """The positive relative error of ``name`` whose :func:`rest_bias` reaches ``cap`` in
    magnitude (nan if none up to ``largest``)."""
    def f(rel):
        return abs(rest_bias(plant, output, name, rel)) - cap

    if f(largest) < 0:
        return math.nan
    lo, hi = 0.0, float(largest)  # f(0) = -cap < 0 <= f(hi): bisection to 1e-6
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return hi


def bias_runs(plant, output: float, name: str, rels, t_final: float, tail: float) -> dict:
    """``nested_integral`` with the plant's default gains on its sine reference from the
    equilibrium at ``output``, the controller's ``name`` wrong by each of ``rels``,
    continuous time, no voltage limit: ``{rel: (status, t_stop, tail RMS of x1 - x1*
    over the last ``tail`` s or nan if stopped)}``."""
    params = plant_params_class(plant)()
    x0 = equilibrium_state(output, params, plant)
    out = {}
    for rel in rels:
        r = simulate("nested_integral", "sine", x0, t_final=t_final, plant=plant,
                     controller_params=params.perturbed(**{name: float(rel)}))
        keep = r.t >= t_final - tail - 1e-12
        rms = (float(np.sqrt(np.mean((r.x[keep, 0] - r.x1_ref[keep]) ** 2))) if r.completed
               else math.nan)
        out[float(rel)] = (r.status, float(r.t_stop), rms)
    return out
