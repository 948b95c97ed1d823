"""Markdown of the region of attraction and of the critical current (``docs/SWEEPS.md``),
from :mod:`maglev_sym.analysis.attraction`.
"""

from __future__ import annotations

import numpy as np

from ..analysis.attraction import CriticalCurrent, RegionOfAttraction
from ..analysis.sweeps import CLASSES, MERGE, T_SINE, TAIL, TOL_STRICT, bridged, intervals
from ..studies.experiments import PAPER_X0
from .sweep_figures import LABELS, pct
from .sweeps import fmt_counts, fmt_intervals

__all__ = ["roa_markdown", "critical_current_markdown"]


def roa_markdown(r: RegionOfAttraction, voltage=None) -> list[str]:
    """The region-of-attraction section (one column per controller); ``voltage``: the
    check of the guaranteed voltage region (:func:`voltage_markdown`)."""
    md = []
    say = md.append
    x1, x3, cls, ok, xe, eq_ok = r.x1, r.x3, r.cls, r.ok, r.xe, r.eq_ok
    ctrl = r.controllers
    nk = len(ctrl)
    n1, n3, ne = len(x1), len(x3), len(xe)
    (m1, m3), n_mirror, mism = r.mirror_shape, r.n_mirror, r.mismatches
    n = n1 * n3
    cell = (x1[1] - x1[0]) * (x3[1] - x3[0])
    say("## Region of attraction over (x1(0), x3(0))")
    say("")
    say(f"Sinusoidal reference 0.4 + 0.1 sin(pi t/4), each controller's default gains, "
        f"x2(0) = 0, horizon {T_SINE:g} s, dt = 1 ms, continuous-time control; grid x1(0) in "
        f"[-1, 1.5] rad ({n1} points) x x3(0) in [0, 14] A ({n3} points), {nk * n} runs "
        f"({nk} controllers: every one of the registry). A run *tracks* if it completes and "
        f"the RMS of e over the last {TAIL['sine']:g} s is below {TOL_STRICT:g} rad. The "
        f"*area* counts a grid cell ({cell:.4g} rad A) per tracking point. Figure: "
        "`figures/sweep_roa.png`.")
    say("")
    say("| outcome | " + " | ".join(ctrl) + " |")
    say("|---|" + "---|" * nk)
    for c in CLASSES:
        ks = [int(np.count_nonzero(cls[i] == c)) for i in range(nk)]
        if any(ks):
            say(f"| {LABELS[c]} | " + " | ".join(f"{k} ({pct(k, n)})" for k in ks) + " |")
    say("| area tracked [rad A] | " + " | ".join(f"{ok[i].sum() * cell:.3g}" for i in range(nk))
        + " |")
    say("")
    j05 = int(np.argmin(np.abs(x3 - 0.5)))
    seg = (x1 >= -0.5 - 1e-12) & (x1 <= 0.5 + 1e-12)
    for i, c in enumerate(ctrl):
        f8 = int(np.count_nonzero(ok[i][seg, j05]))
        f8_x = ", ".join(f"{v:+.3f}" for v in x1[seg][ok[i][seg, j05]])
        say(f"* `{c}`: on Fig. 8's line (x3(0) = {x3[j05]:g} A, x1(0) in [-0.5, 0.5], "
            f"{int(seg.sum())} grid points) tracks from {f8}"
            f"{f' (x1(0) = {f8_x} rad)' if 0 < f8 <= 4 else ''}; along the equilibrium "
            f"current ({ne} angles in [-1, 1.5] rad) from {int(eq_ok[i].sum())}, at the "
            f"angles (gaps of up to {MERGE} grid points bridged) "
            f"{fmt_intervals(intervals(xe, eq_ok[i], MERGE), 'rad', 3)}, not tracking inside "
            f"them: {fmt_counts(bridged(eq_ok[i], r.eq_outcome[i * ne:(i + 1) * ne]))}.")
    say(f"* The closed loop is symmetric in the sign of the current: on a {m1} x {m3} "
        f"grid with x3(0) = +/-[0.5, 14] A, {mism} of {n_mirror} runs (all controllers) "
        "differ in outcome between x3(0) and -x3(0), so only x3(0) >= 0 is mapped.")
    say("* The column x1(0) = 0 (on the singular set sin x1 = 0, where k = x3 / sin x1 "
        "cannot be formed) stops at once (zero_air_gap). Elsewhere a crossing of x1 = 0 "
        "is removable for the linearizing laws with the exact model and passes (the "
        "continuous-time loop integrates k, docs/C_CONTRACT.md); zero_air_gap points are "
        "crossings that are singular: the LQR (not a linearizing law), a controller "
        "inductance other than the plant's (the robustness sweeps), or the voltage "
        "clipped at the crossing.")
    say("")
    return md


def critical_current_markdown(c: CriticalCurrent) -> list[str]:
    """The critical-current table (one column per controller)."""
    md = []
    say = md.append
    nc, rows, ctrl = c.n_points, c.rows, c.controllers
    say("### Which initial currents work at a given angle")
    say("")
    say(f"x3(0) scanned on a {nc}-point grid, same setup; intervals of x3(0) from which "
        f"the run tracks (tail RMS e < {TOL_STRICT:g} rad), with gaps of up to {MERGE} "
        "grid points bridged and the outcomes of the points in those gaps:")
    say("")
    say("| x1(0) | scanned x3(0) | equilibrium current | " + " | ".join(ctrl) + " |")
    say("|---|---|---|" + "---|" * len(ctrl))

    def gap(g):
        return f" (in the gaps: {fmt_counts(g)})" if g else ""

    for a, hi, ieq, iv, step, gaps in rows:
        say(f"| {a:g} rad | [0, {hi:g}] A, step {step:.3g} A | {ieq:.4f} A | "
            + " | ".join(f"{fmt_intervals(iv[k], nd=3)}{gap(gaps[k])}"
                         for k in range(len(ctrl))) + " |")
    say("")
    k_n = list(ctrl).index("nested") if "nested" in ctrl else None
    if k_n is not None:
        inside = any(a <= PAPER_X0[2] <= b for a, b in rows[0][3][k_n])
        say(f"The paper's x3(0) = {PAPER_X0[2]:g} A at x1(0) = {PAPER_X0[0]:g} rad is "
            + ("inside" if inside else "outside") + " the nested controller's intervals"
            + ("." if inside else ": its failure (docs/REPRODUCTION.md) is not an isolated "
               "bad point, the start lies outside the region of attraction."))
        say("")
    return md
