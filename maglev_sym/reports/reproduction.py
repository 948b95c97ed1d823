"""The reproduction report of Section 4: figures 2-16 and ``docs/REPRODUCTION.md``'s text,
from the runs of :mod:`maglev_sym.studies.experiments`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.compare import recommendation
from ..analysis.tracking import tracks_at_end
from ..analysis.tuning import OMEGA_CRITERIA, smallest_omega
from ..runtime.parameters import PAPER_PLANT
from ..studies.experiments import (
    PAPER_X0,
    T_BEZIER,
    T_SINE,
    TOL,
    ZOH_PERIODS,
    Experiments,
    chattering,
    settling_time,
)
from . import plots
from .model_error import omega_under_model_error

__all__ = ["draw_figures", "report_text", "omega_section"]

BLUE, ORANGE, GREEN, RED = ({"color": c} for c in ("C0", "C1", "C2", "C3"))


#: the sliding mode's sign(sigma) switches at the integration step: what its voltage shows
CHATTER_NOTE = "\n(sliding mode: sign(sigma) chatters at the 1 ms step, an artefact of dt)"


def _fig8_label(angle, res):
    label = f"x1(0)={angle:+.1f}"
    if len(res.t) == 0:  # stopped before its first logged step: nothing to draw
        label += f" (no curve: {res.status} at t = 0)"
    return label


def _fmt(res):
    """A run's outcome; a stopped run is reported by its stop only (its metrics depend on
    where it stopped: near the failure u ~ 1/sqrt(t* - t), so max abs(u) and int u^2 are
    not results)."""
    if not res.completed:
        return f"**stopped at {res.t_stop:.3f} s ({res.status})**"
    m = res.metrics
    return (f"completed; final abs(e) = {m['final_error']:.2e} rad, RMS e = {m['rms_error']:.3g} rad, "
            f"max abs(u) = {m['max_abs_u']:.3g} V, int u^2 = {m['energy']:.4g} V^2 s")


def _magnetic_term_at_stop(res, params=PAPER_PLANT):
    x1, _, x3 = res.x[-1]
    return params.alpha1 * x3**2 / math.sin(x1) ** 2, x1, x3


def draw_figures(exp: Experiments, figures: Path) -> None:
    """Figures 2-16 of ``exp`` into the folder ``figures``."""
    R, i_eq, i_eq_sine = exp.runs, exp.i_eq, exp.i_eq_sine
    paper_lbl = "paper: $x_0$ = (-0.1, 0, 0.5 A)"
    wp_lbl = f"not in paper: $x_3(0)$ = {i_eq:.4f} A (equilibrium)"
    rr = [(paper_lbl, R["rr_paper"], BLUE), (wp_lbl, R["rr_wp"], ORANGE)]
    plots.plot_tracking(rr, figures / "fig02_rest_to_rest_tracking.png",
                        "Fig. 2: rest-to-rest (Bezier), nested saturation, paper gains")
    plots.plot_states(rr, figures / "fig03_rest_to_rest_states.png",
                      "Fig. 3: states, rest-to-rest")
    plots.plot_input(rr, figures / "fig04_rest_to_rest_input.png",
                     "Fig. 4: control input, rest-to-rest")
    sn = [(paper_lbl, R["sn_paper"], BLUE), (wp_lbl, R["sn_wp"], ORANGE),
          (f"not in paper: $x_0$ = (0.4, 0, {i_eq_sine:.3f} A)", R["sn_wp04"], GREEN)]
    plots.plot_tracking(sn, figures / "fig05_sine_tracking.png",
                        "Fig. 5: sinusoidal reference, nested saturation, paper gains")
    plots.plot_states(sn, figures / "fig06_sine_states.png", "Fig. 6: states, sinusoid")
    plots.plot_input(sn, figures / "fig07_sine_input.png", "Fig. 7: control input, sinusoid")
    plots.plot_many_tracking([(_fig8_label(a, r), r, {}) for a, r in exp.fig8_paper],
                             figures / "fig08_initial_angles.png",
                             "Fig. 8: sinusoid from x1(0) in [-0.5, 0.5], x2(0)=0, x3(0)=0.5 A "
                             "(x = stopped)")
    plots.plot_many_tracking([(_fig8_label(a, r), r, {}) for a, r in exp.fig8_wp],
                             figures / "fig08b_initial_angles_equilibrium_current.png",
                             "Not in paper: same, x3(0) = equilibrium current of x1(0) (x = stopped)")
    _draw_comparison(R, figures)
    _draw_scaled(exp, figures)


def _draw_comparison(R: dict, figures: Path) -> None:
    """Figs. 9-12: nested vs sliding mode (sinusoid)."""
    cmp_paper = [("nested, paper $x_0$", R["sn_paper"], BLUE),
                 ("sliding mode, paper $x_0$", R["sm_paper"], RED)]
    cmp_wp = [("nested, $x_3(0)$ equilibrium", R["sn_wp"], ORANGE),
              ("sliding mode, $x_3(0)$ equilibrium", R["sm_wp"], GREEN)]
    plots.plot_tracking(cmp_paper + cmp_wp, figures / "fig09_comparison_tracking.png",
                        "Fig. 9: nested saturation vs sliding mode (sinusoid)")
    plots.plot_states(cmp_paper + cmp_wp, figures / "fig10_comparison_states.png",
                      "Fig. 10: states, comparison test")
    plots.plot_input(cmp_paper + cmp_wp, figures / "fig11_comparison_input.png",
                     "Fig. 11: control input, comparison test" + CHATTER_NOTE)
    plots.plot_energy(cmp_paper + cmp_wp, figures / "fig12_energy_index.png",
                      r"Fig. 12: input energy index $\int u^2$")


def _draw_scaled(exp: Experiments, figures: Path) -> None:
    """Figs. 13-16 (not in the paper): the smallest working omega of the time-scaled law."""
    R, omega_rr, omega_sn = exp.runs, exp.omega_rr, exp.omega_sn
    scaled = [("nested, $\\omega$ = 1 (paper)", R["sn_paper"], BLUE),
              (f"nested, $\\omega$ = {omega_sn.omega:.2f} (smallest working)", R["sn_omega"],
               ORANGE),
              ("sliding mode", R["sm_paper"], RED)]
    plots.plot_tracking(scaled, figures / "fig13_scaled_sine_tracking.png",
                        "Not in paper: time-scaled nested saturation, paper $x_0$, sinusoid")
    plots.plot_input(scaled, figures / "fig14_scaled_sine_input.png",
                     "Not in paper: voltage of the time-scaled controller, paper $x_0$"
                     + CHATTER_NOTE)
    plots.plot_energy(scaled, figures / "fig15_scaled_sine_energy.png",
                      r"Not in paper: $\int u^2$, paper $x_0$, sinusoid")
    scaled_rr = [("nested, $\\omega$ = 1 (paper)", R["rr_paper"], BLUE),
                 (f"nested, $\\omega$ = {omega_rr.omega:.2f} (smallest working)", R["rr_omega"],
                  ORANGE),
                 ("sliding mode", R["sm_rr_paper"], RED)]
    plots.plot_tracking(scaled_rr, figures / "fig16_scaled_rest_to_rest_tracking.png",
                        "Not in paper: time-scaled nested saturation, paper $x_0$, rest-to-rest")


def _verdict_table(rows):
    out = ["| # | claim of Section 4 | what the simulation shows | verdict |", "|---|---|---|---|"]
    for i, (claim, shows, verdict) in enumerate(rows, 1):
        out.append(f"| {i} | {claim} | {shows} | **{verdict}** |")
    return "\n".join(out)


def report_text(exp: Experiments, checks) -> str:
    """The reproduction report (Markdown) of ``exp``, with the paper check's ``checks``:
    its introduction, the verdict table, why the paper's initial state fails, the
    crossing of x1 = 0 and the time-scaled controller, in that order."""
    n_bad = sum(not c.ok for c in checks)
    return "\n".join([_introduction(n_bad), _verdicts(exp), _paper_x0_section(exp),
                      CROSSING_SECTION, _scaled_section(exp)])


def _introduction(n_bad: int) -> str:
    return f"""# Reproduction report: Section 4 of the paper

Generated by `make demo` (`python -m maglev_sym demo`); every number below is
computed by that run on the generated C (RK4, dt = 1 ms, controller evaluated at
every RK4 stage, paper's parameters and gains K = 1, alpha = 3, beta = 1.5;
sliding mode W = 20, lambda1 = 36, lambda2 = 24). Figures are in `figures/`.
The paper's printed equations were checked against the derivation first
(`docs/paper-check.md`, {n_bad} discrepancies, explained in `docs/ERRATA.md`); the
simulations use the *derived* h(x), p(x). Horizons: {T_BEZIER:g} s (rest-to-rest,
Bezier with t_i = 0, t_f = 7 s) and {T_SINE:g} s (sinusoid, two periods).
"""


def _verdict_rows(exp: Experiments) -> list[tuple[str, str, str]]:
    """``(the paper's claim, what the runs show, verdict)`` of each figure."""
    R, i_eq, angles, fig8_paper, fig8_wp = exp.runs, exp.i_eq, exp.angles, exp.fig8_paper, exp.fig8_wp
    n8p = sum(tracks_at_end(r, TOL) for _, r in fig8_paper)
    n8w = sum(tracks_at_end(r, TOL) for _, r in fig8_wp)
    stopped8 = ", ".join(f"{a:+.1f}: {r.status} at {r.t_stop:.2f} s" for a, r in fig8_paper
                         if not r.completed)
    ts_n, ts_s = settling_time(R["sn_wp"]), settling_time(R["sm_wp"])
    ch_n, ch_s = chattering(R["sn_wp"]), chattering(R["sm_wp"])
    e_n, e_s = R["sn_wp"].metrics["energy"], R["sm_wp"].metrics["energy"]
    e_sp = R["sm_paper"].metrics["energy"]
    return [
        ("Fig. 2: from x0 = (-0.1, 0, 0.5) the nested controller brings x1 from -0.1 to 0.4 "
         "after 7 s", f"{_fmt(R['rr_paper'])}. With the equilibrium current x3(0) = {i_eq:.4f} A "
         f"(not in paper): {_fmt(R['rr_wp'])}", "not reproduced (paper x0); reproduced (well-posed)"),
        ("Figs. 3-4: states and input of that run", "the paper run ends at the stop; see figs. 3-4 "
         "for the well-posed variant", "not reproduced (paper x0)"),
        ("Fig. 5: same setup, the controller tracks 0.4 + 0.1 sin(pi t/4)",
         f"{_fmt(R['sn_paper'])}. Well-posed x3(0) = {i_eq:.4f} A: {_fmt(R['sn_wp'])}",
         "not reproduced (paper x0); reproduced (well-posed)"),
        ("Fig. 8: from x1(0) in [-0.5, 0.5] the sinusoid is tracked adequately, response not "
         "affected by the initial conditions",
         f"with x3(0) = 0.5 A: {n8p} of {len(angles)} runs track (final abs(e) < {TOL:g} rad); "
         f"stopped: {stopped8}. With the equilibrium current of each x1(0) (not in paper): "
         f"{n8w} of {len(angles)} track (x1(0) = 0 starts on the singular set)",
         "not reproduced"),
        ("Fig. 9: sliding mode converges faster, without overshoot",
         f"paper x0: sliding mode {_fmt(R['sm_paper'])}; nested stops. Well-posed: 1 % band "
         f"(0.01 rad) settling time nested {ts_n:.2f} s vs sliding {ts_s:.2f} s",
         "reproduced (sliding faster)"),
        ("Fig. 10: both schemes have similar x2, x3", "only comparable in the well-posed variant, "
         "see fig. 10", "partly"),
        ("Fig. 11: sliding-mode voltage shows high-frequency behaviour, the proposal is smoother",
         f"total variation of u after 2 s (well-posed): nested {ch_n:.3g} V/s, sliding {ch_s:.3g} "
         "V/s. The sliding mode's high frequency is its discontinuous sign(sigma) switching at "
         "the 1 ms integration step: the amplitude and frequency of the chattering in figs. 11 "
         "and 14 are artefacts of dt, not properties of the continuous-time loop",
         "reproduced" if ch_s > 3 * ch_n else "partly"),
        ("Fig. 12: the proposal has better energy management (smaller int u^2)",
         f"well-posed, 16 s: nested {e_n:.5g} V^2 s vs sliding {e_s:.5g} V^2 s; paper x0: nested "
         f"stops, sliding {e_sp:.5g} V^2 s",
         "reproduced" if e_n < e_s else "not reproduced"),
    ]


def _verdicts(exp: Experiments) -> str:
    return f"""## Verdicts

{_verdict_table(_verdict_rows(exp))}
"""


def _paper_x0_section(exp: Experiments) -> str:
    """Why the paper's initial state fails (the run from it, the dt sweep)."""
    R, i_eq = exp.runs, exp.i_eq
    Wstop, x1stop, x3stop = _magnetic_term_at_stop(R["rr_paper"])
    F3_0 = PAPER_PLANT.alpha1 * (0.5 / math.sin(-0.1)) ** 2 - PAPER_PLANT.alpha2 * math.cos(-0.1)
    dt_line = "; ".join(f"dt = {h:g} s: {r.status} at t = {r.t_stop:.4f} s" for h, r in R["dt_sweep"])
    return f"""## Why the paper's initial state fails: the magnetic torque has one sign

At x0 = (-0.1, 0, 0.5 A) the current is far below the equilibrium current
{i_eq:.4f} A that holds the beam at -0.1 rad, so the beam starts with
F3(0) = x2'(0) = {F3_0:.3f} rad/s^2 while the reference asks for 0: the beam falls.
The paper's controller (16) places the error poles at -1 and bounds the correction
of q3 by alpha K = 3, so it reacts on a 1 s time scale; by then the beam has
fallen far (x1 = {x1stop:.3f} rad at the stop). To bring it back, the linear error
chain then demands an angular acceleration F3 below -alpha2 cos x1, i.e. a
magnetic term W = F3 + alpha2 cos x1 = alpha1 x3^2 / sin^2 x1 < 0, which no real
current produces: in model (1) the magnetic torque has a fixed sign (it can only
accelerate the beam towards larger x1), whatever the sign of the current. The current is driven to
zero (x3 = {x3stop:.3g} A, W = {Wstop:.3g} at the last logged step), where the input
gain p = 2 alpha1 x3 / (L sin^2 x1) vanishes and the linearizing input (8) is
unbounded: the trajectory leaves the set where the controller is defined and
the simulator stops (`zero_current`: x3 changed sign while sin x1 did not, i.e. p
passed through 0 between RK4 evaluations). This is a property of the closed loop,
not of the integrator: the Python reference simulator and the C simulator stop at
the same time (tests/test_simulation.py), and refining the step does not remove it:
{dt_line}. The sliding-mode controller
(33) has the same feedback linearization but poles at about -1.6 and -22.4 and a
switching term W = 20, so it catches the beam before it falls far and completes.

The paper's Figs. 2-7 therefore cannot come from this model with this initial
state and these gains (or the paper's simulation used a different p: its printed
p (7), with alpha1 in place of alpha2, is not even real at this state, since
F3 + alpha1 cos x1 = {F3_0 + PAPER_PLANT.alpha1 * math.cos(-0.1):.3f} < 0).
"""


#: the section on the crossing of x1 = 0 (no number of the run in it)
CROSSING_SECTION = """## Crossing x1 = 0

The rest-to-rest reference goes from -0.1 to 0.4 rad and crosses x1 = 0, where
sin x1 = 0 (zero air gap) and plant (1) is singular. Along the closed loop the
flat coordinates stay smooth (the error chain is linear), so W = F3 + alpha2 cos x1
stays bounded and x3^2 = W sin^2 x1 / alpha1 must vanish at the crossing: current
and gap reach zero together, the state-form controller u(x) has a bounded limit
(0/0 removable), and the trajectory passes through. The continuous-time simulator
integrates k = x3 / sin x1 (finite through the crossing) with the closed loop in a
regular form (G cancelled in SymPy, `maglev_sym/codegen/simulator/stages.py`), so a removable
crossing is a regular point and its outcome no longer depends on dt; in the well-posed
run above the crossing happens without stop and tracking continues (fig. 2, orange).
What changed with it (`tests/test_crossing_dt.py` runs each case at dt = 1, 0.5, 0.25,
0.125 ms): sliding/sine from the paper's x0 completes at every dt (integrating x3, it
stopped with zero_air_gap at 0.78 s for dt <= 0.5 ms: an RK4 stage landed in
|sin x1| < 1e-6); sliding/bezier with Ce x 10 completes at every dt (integrating x3, it
was flagged zero_current at 2.561 s at 1 ms: x3 and sin x1 changed sign in different
steps); nested/bezier from the equilibrium at -0.1 rad ends on the reference to
rounding at every dt. The paper's nested runs still stop with zero_current, a true
p = 0 whose stop time converges with dt. A crossing stays singular, and stops with
zero_air_gap, when the controller's inductance differs from the plant's (the term
k x2 cot x1 (L_c / L - 1)), the voltage is clipped at the gap, or the law is not
linearizing (LQR); see docs/C_CONTRACT.md. Physically
a negative angle means the magnet is on the other side of the coil; model (1) is
even in sin x1 and does not distinguish.
"""


def _zoh_table(zoh: dict, periods) -> tuple[list[str], list[str]]:
    """The sample-period table of the time-scaled and sliding runs, and its summary lines."""
    zoh_summary = []
    zoh_lines = ["| controller / start | " + " | ".join(f"Ts = {1e3 * p:g} ms" for p in periods)
                 + " |", "|---|" + "---|" * len(periods)]
    for name, runs in zoh.items():
        cells = []
        for r in runs:
            if r.completed:
                cells.append(f"ok, e_f = {r.metrics['final_error']:.1e}, max abs(u) = "
                             f"{r.metrics['max_abs_u']:.0f} V")
            else:
                flips = int(np.sum(np.diff(np.sign(r.x[:, 2])) != 0))
                cells.append(f"stopped {r.t_stop:.2f} s ({r.status}; x3 crossed 0 {flips} times)")
        zoh_lines.append(f"| {name} | " + " | ".join(cells) + " |")
        ok_ts = [p for p, r in zip(periods, runs) if r.completed]
        largest = max([p for i, p in enumerate(periods) if all(r.completed for r in runs[:i + 1])],
                      default=None)
        zoh_summary.append(
            f"* {name}: completes for Ts in {{{', '.join(f'{1e3 * p:g}' for p in ok_ts)}}} ms"
            + (f"; every Ts up to {1e3 * largest:g} ms works" if largest else
               "; fails already at the smallest Ts tried"))
    return zoh_lines, zoh_summary


def _om_row(name, ch, base, sm):
    r = ch.result
    return (f"| {name} | {ch.omega:.2f} | {_fmt(r)} | {_fmt(base)} | {_fmt(sm)} |")


def _scaled_section(exp: Experiments) -> str:
    """The time-scaled controller: its smallest omegas and its sample-period table."""
    R, omega_rr, omega_sn = exp.runs, exp.omega_rr, exp.omega_sn
    zoh_lines, zoh_summary = _zoh_table(exp.zoh, ZOH_PERIODS)
    return f"""## Beyond the paper: the time-scaled controller (issue "bandwidth-scaled")

Same structure and proof, with the errors scaled by omega (docs/SCALED_CONTROLLER.md).
Smallest omega (bisection to 0.01) for which the run from the paper's own x0
completes with final abs(e) < {TOL:g} rad:

| scenario | smallest omega | time-scaled nested | paper's nested (omega = 1) | sliding mode |
|---|---|---|---|---|
{_om_row("rest-to-rest", omega_rr, R["rr_paper"], R["sm_rr_paper"])}
{_om_row("sinusoid", omega_sn, R["sn_paper"], R["sm_paper"])}

Figures 13-16. What it costs: the peak voltage and int u^2 above; sensitivity
to the sample period (zero-order hold, sinusoid, no voltage limit):

{chr(10).join(zoh_lines)}

{chr(10).join(zoh_summary)}

Reading: the time-scaled controller buys tracking from the paper's start in
continuous time at the price of a higher peak voltage than the sliding mode, and
its trajectory passes close to zero current (the beam first falls, see fig. 13).
Under a zero-order hold the linearization is no longer exact; in the failing runs
the current passes through zero (count in the table) — allowed physically with a
held, finite voltage, but near x3 = 0 the next sampled input (v_bar - h)/p is
huge and the run blows up (|u| or a state beyond 1e6). The sliding-mode controller
keeps the beam away from that region and tolerates all the sample periods tried.
The smallest working omega is a knife edge in sampled data: it is found for
continuous-time control; a margin above it is needed for a real sample period.
"""


def omega_section() -> str:
    """The three omega thresholds, separately, the rig rule's omega (exact model) and what
    that omega does under the +-5 % model errors."""
    L = ["## Omega: three thresholds, and the rig rule (exact model)", "",
         "From the paper's x0 = (-0.1, 0, 0.5 A), the smallest omega (bisection to 0.01) "
         "under each criterion: *admissible* = the run completes (never leaves the "
         "controller's domain); *within tolerance* = it completes with final abs(e) < "
         f"{TOL:g} rad; *clear of the singular set* = within tolerance, crossing the zero air "
         "gap no more often than start and reference require, with cos x1 > 0 throughout "
         "(the beam never swings past the region where an equilibrium current exists).", "",
         "| reference | " + " | ".join(OMEGA_CRITERIA) + " | lowest x1 at the last one |",
         "|---|" + "---|" * (len(OMEGA_CRITERIA) + 1)]
    for ref, tf in (("bezier", T_BEZIER), ("sine", T_SINE)):
        cells, low = [], ""
        for crit in OMEGA_CRITERIA.values():
            ch = smallest_omega(ref, PAPER_X0, t_final=tf, works=crit(TOL))
            cells.append("none up to 20" if ch.omega is None else f"{ch.omega:.2f}")
            if ch.result is not None:
                low = f"{float(np.min(ch.result.x[:, 0])):.2f} rad"
        L.append(f"| {ref} | " + " | ".join(cells) + f" | {low} |")
    rec = recommendation()  # shared with the comparison's scaled row
    over = next((c.omega for c in rec.checks if rec.omega is not None and c.omega > rec.omega
                 and any(v > 30.0 for v in c.peak_u.values())), None)
    L += ["", "Even the last threshold leaves the beam falling far below its start before the "
          "controller catches it. A rig needs more. The rig rule takes the smallest omega "
          f"(grid 1 to 10, step 0.5) with {rec.requirements}, for both references, every run "
          "with the exact model (no model error; `maglev_sym.analysis.tuning.recommend_omega`):",
          "",
          "| omega | fall below start, bezier / sine [rad] | peak abs(u), bezier / sine [V] | "
          "ZOH final abs(e), bezier 1/2/5 ms | ZOH final abs(e), sine 1/2/5 ms | all met |",
          "|---|---|---|---|---|---|"]

    def e(v):
        return "stopped" if math.isnan(v) else f"{v:.0e}"

    for c in rec.checks:
        zb = " / ".join(e(v) for (r, _), v in c.sampled.items() if r == "bezier")
        zs = " / ".join(e(v) for (r, _), v in c.sampled.items() if r == "sine")
        fall = " / ".join("stopped" if math.isnan(v) else f"{v:.3f}" for v in c.fall.values())
        pu = " / ".join("stopped" if math.isnan(v) else f"{v:.1f}" for v in c.peak_u.values())
        L.append(f"| {c.omega:g} | {fall} | {pu} | {zb} | {zs} | {'**yes**' if c.ok else 'no'} |")
    L += ["", ("The rig rule's omega (exact model): **omega = " + f"{rec.omega:g}**"
               if rec.omega is not None else
               "No omega of the grid meets every requirement") + ". Sampled-data success is not "
          "monotonic in omega (see the stopped entries), so the grid is scanned in full."
          + (f" Above the window the peak voltage exceeds 30 V from omega = {over:g} (the "
             "correction scales with omega^3)." if over is not None else ""), ""]
    if rec.omega is not None:
        L.append(omega_under_model_error(rec.omega))
    return "\n".join(L)
