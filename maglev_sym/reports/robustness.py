"""Markdown of the robustness to plant-parameter error (``docs/SWEEPS.md``), from
:mod:`maglev_sym.analysis.robustness`: the setup, the Monte Carlo table, the singular
crossings, the one-at-a-time table and why the nested controller is the sensitive one.
"""

from __future__ import annotations

import numpy as np

from ..analysis.robustness import Robustness
from ..analysis.steady_state import first_order
from ..analysis.sweeps import PLANT_ERR, T_SINE, TAIL, TOL_LOOSE, TOL_STRICT
from ..analysis.tracking import tracks_table as tracks
from ..runtime.parameters import PAPER_PLANT, SlidingGains
from ..spec.status import Status
from .sweep_figures import pct

__all__ = ["robustness_markdown"]


def robustness_markdown(r: Robustness) -> list[str]:
    """The robustness section: its setup, the Monte Carlo table, the runs stopped at a
    singular crossing, the one-at-a-time table and the static offsets that explain them."""
    return (_setup(r) + _monte_carlo(r) + _singular_crossings(r) + _one_at_a_time(r)
            + _static_offsets(r))


def _setup(r: Robustness) -> list[str]:
    md = []
    say = md.append
    say("## Robustness to plant-parameter error (nominal controller)")
    say("")
    say(f"The simulated plant's Ce, m, L and R are perturbed, the controller keeps the "
        f"nominal values. Sinusoidal reference, {T_SINE:g} s. Starts: *on reference* = "
        f"(0.4, 0, {r.i_eq04:.4f} A), at rest on the reference; *x1(0)=-0.1 eq.* = "
        f"(-0.1, 0, {r.i_eq:.4f} A), the paper's angle with the equilibrium current; "
        f"the time-scaled nested controller (omega = {r.omega_sine:.2f}, the smallest whose "
        "continuous-time run tracks by this report's definition, tail RMS e < "
        f"{TOL_STRICT:g} rad; docs/REPRODUCTION.md's thresholds use the final error) "
        "from the paper's x0 (-0.1, 0, 0.5). Monte Carlo: "
        f"{r.mc} plants per level, the four errors independent and uniform in +/- level "
        "(same seed at every level: level 2l scales the draws of level l). Figures: "
        "`figures/sweep_robustness_rate.png`, `sweep_robustness_error.png`, "
        "`sweep_robustness_oat.png`.")
    say("")
    return md


def _monte_carlo(r: Robustness) -> list[str]:
    md = []
    say = md.append
    levels = r.levels
    say(f"Share of runs that track, RMS e over the last {TAIL['sine']:g} s < "
        f"{TOL_LOOSE:g} rad (< {TOL_STRICT:g} rad in parentheses); median of that RMS "
        "over the completed runs:")
    say("")
    say("| start / controller | " + " | ".join(f"+/-{100 * lv:g} %" for lv in levels) + " |")
    say("|---|" + "---|" * len(levels))
    for name, *_ in r.configs:
        cells = []
        for lv in levels:
            t = r.mc_res[name, lv]
            n = len(t["status"])
            done = t["status"] == 0
            med = f"{np.median(t['tail_rms_error'][done]):.1e}" if done.any() else "-"
            cells.append(f"{pct(tracks(t, TOL_LOOSE).sum(), n)} "
                         f"({pct(tracks(t, TOL_STRICT).sum(), n)}); med {med}")
        say(f"| {name} | " + " | ".join(cells) + " |")
    say("")
    return md


def _singular_crossings(r: Robustness) -> list[str]:
    """The starts that cross x1 = 0: with the plant's L perturbed (every Monte Carlo plant)
    the crossing is singular (the term k x2 cot x1 (L_c / L - 1)) and the run stops there."""
    md = []
    say = md.append
    gap = Status.ERR_SINGULAR
    shares = []
    for name, *_ in r.configs:
        st = np.concatenate([r.mc_res[name, lv]["status"] for lv in r.levels])
        if np.count_nonzero(st == gap):
            shares.append(f"{name} {pct(np.count_nonzero(st == gap), st.size)}")
    if shares:
        say("Runs that cross x1 = 0 meet a singular crossing when the controller's inductance "
            "is not the plant's (the term k x2 cot x1 (L_c / L - 1) of the regular form, "
            "docs/C_CONTRACT.md): the simulator stops them with zero_air_gap, at every dt, "
            "instead of stepping over the singularity as the x3 form did. Share of the Monte "
            "Carlo runs (all levels) stopped so: " + "; ".join(shares) + ".")
        say("")
    return md


def _one_at_a_time_cell(ok, d, i0) -> str:
    """The largest errors, on both sides of 0 on the grid ``d``, up to which every grid
    value tracks (``ok``), or where it fails."""
    if not ok[i0]:
        return "fails at 0"
    lo = i0
    while lo - 1 >= 0 and ok[lo - 1]:
        lo -= 1
    hi = i0
    while hi + 1 < len(d) and ok[hi + 1]:
        hi += 1

    def side(k, nxt):
        if k == i0:
            return f"fails at {100 * d[nxt]:+.3g} %"
        end = k in (0, len(d) - 1)
        return f"{100 * d[k]:+.3g} %" + (" (grid end)" if end else "")

    return f"{side(lo, i0 - 1)} / {side(hi, i0 + 1)}"


def _one_at_a_time(r: Robustness) -> list[str]:
    md = []
    say = md.append
    d = r.deltas
    say(f"One parameter at a time (grid {len(d)} values in +/-{100 * max(r.oat):g} %): the "
        f"largest relative error, on both sides, up to which every grid value still "
        f"tracks with tail RMS e < {TOL_LOOSE:g} rad:")
    say("")
    say("| start / controller | " + " | ".join(PLANT_ERR) + " |")
    say("|---|" + "---|" * len(PLANT_ERR))
    i0 = int(np.flatnonzero(d == 0.0)[0])
    for name, *_ in r.configs:
        cells = [_one_at_a_time_cell(tracks(r.oat_res[name, p], TOL_LOOSE), d, i0)
                 for p in PLANT_ERR]
        say(f"| {name} | " + " | ".join(cells) + " |")
    say("")
    return md


def _static_offsets(r: Robustness) -> list[str]:
    """Why: the static offset a model error leaves in the linear error chain."""
    md = []
    say = md.append
    d, oat_res = r.deltas, r.oat_res
    on_ref = {c: name for name, c, start, *_ in r.configs
              if start.get("x1_0") == 0.4 and "gain.omega" not in start}
    a2c = PAPER_PLANT.alpha2 * np.cos(0.4)
    lam1 = SlidingGains().lambda1

    c_r = {c: first_order(c, "R") or 0.0 for c in ("nested", "sliding")}
    say("Why the nested controller is so sensitive: an error eps in Ce or m makes the "
        "controller's flat coordinate F3 (angular acceleration) wrong by about "
        f"delta = eps alpha2 cos x1 (alpha2 cos 0.4 = {a2c:.3f} rad/s^2). With the "
        "paper's gains the unsaturated nested law is v = -e1 - 3 e2 - 3 e3, so at rest "
        "the angle error settles at 3 delta; the sliding surface e3 + lambda2 e2 + "
        f"lambda1 e1 = 0 leaves delta / lambda1 (lambda1 = {lam1:g}), {3 * lam1:g} times "
        "less. Neither law has integral action. Errors in L and R do not enter F3 but "
        "the jerk channel h + p u, with unit DC gain: at rest the jerk mismatch leaves "
        "e1 = -(mismatch)/k1 with k1 = omega^3 = 1, and the exact rest point of the "
        "closed loop (`analysis.steady_state`, Brent's method on the generated C) moves "
        f"by abs(d e1 / d eps) = {abs(c_r['nested']):.4g} rad per unit relative error in "
        f"R for the nested controller and {abs(c_r['sliding']):.2g} for the sliding mode, "
        "whose discontinuous switching (W = 20) rejects it; the saturations never engage "
        "at these levels, so the bound alpha K plays no part. Static prediction vs the "
        "measured tail RMS error (start on the reference):")
    say("")
    say("| error eps | delta [rad/s^2] | nested: 3 delta | nested measured, Ce / m | "
        "sliding: delta/lambda1 | sliding measured, Ce / m |")
    say("|---|---|---|---|---|---|")
    for target in (0.005, 0.02):
        i = int(np.argmin(np.abs(d - target)))
        eps = d[i]
        meas = {c: " / ".join(
            f"{oat_res[on_ref[c], p]['tail_rms_error'][i]:.2e}"
            if oat_res[on_ref[c], p]["status"][i] == 0 else "stopped" for p in ("Ce", "m"))
            for c in ("nested", "sliding")}
        delta = eps * a2c
        say(f"| {100 * eps:+.3g} % | {delta:.3g} | {3 * delta:.2e} | {meas['nested']} | "
            f"{delta / lam1:.2e} | {meas['sliding']} |")
    say("")
    return md
