"""Markdown of :mod:`maglev_sym.analysis.model_error`: a row's +-5 % set as a table, and
what the rig rule's omega does under model error (docs/REPRODUCTION.md, "Omega")."""

from __future__ import annotations

import math

from ..analysis.compare import N_RANDOM, PERTURBATIONS, SAMPLE_PERIODS, TARGET, X0, Row
from ..analysis.model_error import ModelErrorSet, model_error_set

__all__ = ["set_table", "omega_under_model_error", "ts_name"]


def ts_name(ts) -> str:
    """"continuous" or "ZOH 5 ms"."""
    return "continuous" if ts is None else f"ZOH {1e3 * ts:g} ms"


def _e(v: float) -> str:
    return "none completed" if math.isnan(v) else f"{v:.2e}"


def set_table(s: ModelErrorSet) -> str:
    """The tail RMS errors [rad] of ``s``, one column per sample period."""
    cols = list(SAMPLE_PERIODS)
    worst_one = max(s.one.values(), key=lambda vc: -1 if math.isnan(vc[0]) else vc[0])[1]
    n_rand = (s.n_runs // len(cols)) - 1 - len(PERTURBATIONS)
    lines = ["| case | " + " | ".join(ts_name(t) for t in cols) + " |",
             "|---|" + "---|" * len(cols),
             "| no model error | " + " | ".join(_e(s.exact[t]) for t in cols) + " |",
             f"| worst of +-5 % on {', '.join(dict(PERTURBATIONS))} one at a time "
             f"({worst_one}) | " + " | ".join(_e(s.one[t][0]) for t in cols) + " |",
             f"| worst of {n_rand} random combinations (all four within +-5 %) | "
             + " | ".join(_e(s.random_worst[t]) for t in cols) + " |",
             f"| median of the {n_rand} random combinations | "
             + " | ".join(_e(s.random_median[t]) for t in cols) + " |"]
    return "\n".join(lines)


def omega_under_model_error(omega: float, n_random: int = N_RANDOM) -> str:
    """What the rule above does not test: the scaled nested law at ``omega`` over the
    +-5 % set of the comparison (and ``nested_integral`` there for contrast)."""
    s = model_error_set(Row(f"nested, omega = {omega:g}", "nested", (("omega", float(omega)),)),
                        n_random)
    ni = model_error_set(Row("nested_integral", "nested_integral"), n_random)
    return "\n".join([
        "**What the rule does not test: model error.** Every run of the rule above uses the "
        "exact model (the controller's parameters are the plant's), so it says nothing about "
        "a rig whose parameters are known to a few per cent. Measured on the sine from the "
        f"equilibrium at {X0[0]:g} rad (x0 = {X0}), the +-5 % set of `maglev-sym compare` "
        f"(`maglev_sym.analysis.model_error.model_error_set`: {s.n_runs} runs, "
        f"{len(PERTURBATIONS)} one-at-a-time errors and {n_random} random combinations of Ce, "
        "m, R, L, each in continuous time and under a ZOH of 1, 2, 5 ms, abs(u) <= 30 V; tail "
        f"RMS of x1 - x1* over t in [8, 16] s, target {TARGET:g} rad), the nested law at "
        f"omega = {omega:g} has no integral action and leaves a steady error:", "",
        set_table(s), "",
        f"{s.meets} of {s.n_errors} runs with a model error meet {TARGET:g} rad; the worst "
        f"misses it by a factor {s.worst / TARGET:.1f} and the median random combination by "
        f"{s.random_median[None] / TARGET:.1f} (continuous time). One at a time, the errors "
        "of Ce, m and R miss it by a factor "
        f"{_ratio_range(s, ('Ce', 'm', 'R'))} and the errors of L "
        + ("meet it" if max(_one(s, ("L",))) < TARGET else
           f"reach {max(_one(s, ('L',))):.3g} rad") + ". So omega = "
        f"{omega:g} is the rig rule's answer for an exactly known plant, not a setting that "
        f"meets {TARGET:g} rad on a rig: at the same omega, the integral "
        f"action of `nested_integral` (docs/NESTED_INTEGRAL.md) meets it in {ni.meets} of "
        f"{ni.n_errors} runs (worst {ni.worst:.2e} rad).", ""])


def _ratio_range(s: ModelErrorSet, names) -> str:
    """``"23-50"``: the range of the one-at-a-time tail RMS of the errors of ``names``
    (both signs, every sample period) divided by the target."""
    return f"{min(_one(s, names)) / TARGET:.0f}-{max(_one(s, names)) / TARGET:.0f}"


def _one(s: ModelErrorSet, names) -> list[float]:
    return [v for (n, _, _), v in s.cases.items() if n in names]
