"""Markdown (``docs/CONTROLLERS.md``) of the controller comparison of
:mod:`maglev_sym.analysis.compare` (figures: :mod:`.compare_figures`).  Every table iterates over the
comparison's rows (the registry plus the scaled rows); every number is
taken from the runs of :func:`maglev_sym.analysis.compare.run_all`.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import compare as C
from ..analysis.steady_state import bias_term, rest_error, stateless
from ..controllers import controllers, default_gains, lqr
from ..plants import default_plant
from ..runtime.parameters import PlantParams
from .compare_figures import ts_label
from .margins import compare_section, summary_cells

#: the command that writes the comparison (named in the report)
COMMAND = "maglev-sym compare"

__all__ = ["COMMAND", "document"]


# ---------------------------------------------------------------- formatting
def _fmt(v, spec=".3g"):
    return "--" if v is None else format(v, spec)


def _case(r) -> str:
    """Tail RMS, or the stop reason and time of a run that did not complete."""
    if r["tail_rms"] is None:
        if r["status"] == C.CROSSED:
            return f"sin x1 <= 0 @ {r['t_stop']:.3g} s"
        return f"stop {r['status']} @ {r['t_stop']:.3g} s"
    flag = "" if r["tail_rms"] < C.TARGET else " ✗"
    return f"{r['tail_rms']:.2e}{flag}"


def _worst(cases: list) -> tuple[str, str]:
    """The worst tail RMS of a set of runs and its ratio to the target."""
    stopped = [x for x in cases if x["tail_rms"] is None]
    if stopped:
        return f"{len(stopped)} failed", "fails"
    w = max(x["tail_rms"] for x in cases)
    return f"{w:.2e}", ("meets" if w < C.TARGET else f"misses x{w / C.TARGET:.3g}")


def _ts_cell(v) -> str:
    if v is None:
        return "none (not even continuous)"
    if v == 0.0:
        return "continuous only"
    end = " (grid end)" if v == C.TS_GRID[-1] else ""
    return f"{v * 1e3:g} ms{end}"


# ---------------------------------------------------------------- the document
def _gains_text(name: str, overrides: dict | None = None) -> str:
    g = default_gains(name, default_plant())
    if overrides:
        g = g.replace(**overrides)
    return ", ".join(f"{f} = {getattr(g, f):.6g}" for f in g.__dataclass_fields__)


def _bandwidth_facts() -> dict:
    def fmt(ps):
        return ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" if abs(p.imag) > 1e-9 else f"{p.real:.4g}"
                         for p in np.sort_complex(ps))

    A, _ = lqr.jacobian()
    return {"lqr_poles": fmt(lqr.closed_loop_poles(lqr.GAINS.defaults)),
            "open_poles": fmt(np.linalg.eigvals(A)), "q1": lqr.Q1_MATCHED}


def _comparison_table(c) -> list[str]:
    s = C.summary(c)
    n_set = next(iter(s.values()))["n_set"]
    L = ["## The comparison\n",
         "One row per controller of the registry (`maglev_sym.controllers.controllers()`) "
         "and the scaled nested and super-twisting rows. *Tracking*: tail RMS error over the "
         f"last period (t in [{C.TAIL_START:g}, {C.T_FINAL:g}] s, the one steady-state "
         "window of `maglev_sym/analysis/tracking.py`, also that of docs/SWEEPS.md) with "
         "the exact model, continuous time, no voltage limit; *peak abs(u)* and *integral "
         "u^2* of that run (quadrature below); *RoA area*: the area "
         f"of the {c.roa_grid[0]} x {c.roa_grid[1]} grid over x1(0) in "
         f"[{C.ROA_BOX[0][0]:g}, {C.ROA_BOX[0][1]:g}] rad, x3(0) in "
         f"[{C.ROA_BOX[1][0]:g}, {C.ROA_BOX[1][1]:g}] A (x2(0) = 0) from which the run "
         "completes with tail RMS < 1e-3 rad (each grid point stands for one cell; the box "
         f"has area {(C.ROA_BOX[0][1] - C.ROA_BOX[0][0]) * (C.ROA_BOX[1][1] - C.ROA_BOX[1][0]):g}"
         " rad A); *+-5 % set*: the "
         f"{n_set} runs with the controller's model wrong (8 one at a time, "
         f"{len(c.errors)} random combinations, each in continuous time and under a ZOH of "
         "1, 2, 5 ms, |u| <= 30 V): the worst tail RMS over the runs that completed, how "
         "many failed (stopped or crossed sin x1 = 0), and the share that meets 1e-3 rad; "
         "*largest Ts*: the end of the contiguous range of ZOH periods "
         f"{{{', '.join(f'{t * 1e3:g}' for t in C.TS_GRID)}}} ms that meet 1e-3 rad with the "
         "exact model and |u| <= 30 V; *PM / Ms*: phase margin and sensitivity peak of the "
         "loop linearised at 0.4 rad and cut at the plant input; *1-sample delay*: tail RMS "
         "of the firmware loop (x1, x3 measured), ZOH 5 ms, without -> with one sample of "
         "delay (both: \"Robustness as numbers\" below).\n",
         "| controller | tracking [rad] | peak abs(u) [V] | integral u^2 [V^2 s] | RoA area "
         "[rad A] | +-5 % set: worst [rad] (failed) | +-5 % set: meets 1e-3 | largest Ts | "
         "PM / Ms | 1-sample delay [rad] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for row in c.rows:
        v = s[row.label]
        tr = _fmt(v["tail_rms"], ".2e") if v["tail_rms"] is not None else v["status"]
        worst = _fmt(v["worst"], ".2e")
        L.append(f"| {row.label} | {tr} | {_fmt(v['peak_u'], '.4g')} | "
                 f"{_fmt(v['energy'], '.5g')} | {v['roa']:.3g} | {worst} ({v['n_failed']}) | "
                 f"{v['meets']}/{v['n_set']} ({100.0 * v['meets'] / v['n_set']:.1f} %) | "
                 f"{_ts_cell(v['ts'])} | "
                 + " | ".join(summary_cells(c.margins[row.label], c.delay[row.label])) + " |")
    best = [k for k, v in s.items() if v["n_failed"] == 0 and v["worst"] is not None
            and v["worst"] < C.TARGET]
    L.append("")
    if best:
        L.append(f"Meeting 1e-3 rad over the whole +-5 % set: {', '.join(best)}.\n")
    else:
        closest = min((v["worst"] / C.TARGET, k) for k, v in s.items()
                      if v["worst"] is not None and v["n_failed"] == 0) if any(
            v["n_failed"] == 0 and v["worst"] is not None for v in s.values()) else None
        L.append("**No controller meets 1e-3 rad over the +-5 % set.** "
                 + (f"Closest: {closest[1]}, whose worst run misses by a factor "
                    f"{closest[0]:.3g}; " if closest else "")
                 + "by how much each misses, and why, in the sections below.\n")
    L.append("![summary](../figures/compare_summary.png)\n")
    return L


def _controllers_table(c) -> list[str]:
    reg = controllers()
    L = ["## The controllers\n", "| row | registered controller | law | gains |",
         "|---|---|---|---|"]
    for row in c.rows:
        L.append(f"| {row.label} | `{row.controller}` | {reg[row.controller].title} | "
                 f"{_gains_text(row.controller, row.gain_overrides)} |")
    L.append("")
    L.append(f"The scaled nested row is the nested law at omega = {C.scaled_omega():g}: the "
             "smallest omega of `tuning.OMEGA_GRID` that meets the rig rule of "
             "`tuning.recommend_omega` from the paper's x0 (continuous tracking with peak "
             "abs(u) <= 30 V, the beam falling at most 0.05 rad, and tracking under a ZOH of "
             "1, 2, 5 ms with abs(u) <= 30 V; docs/REPRODUCTION.md, \"Omega\", "
             "docs/SCALED_CONTROLLER.md). The scaled super-twisting row applies the same "
             "bandwidth to the super-twisting rule (`super_twisting.gains_for_bandwidth`: "
             "surface (s + omega)^2, L = beta omega^4, k1 = 2 sqrt(L), k2 = 2 L; "
             "docs/SUPER_TWISTING.md).\n")
    return L


def _bandwidth_section() -> list[str]:
    bw = _bandwidth_facts()
    return [
        "## Matched bandwidth: the rule\n",
        "The nested controller (16), unsaturated, with q = T diag(1, 1/omega, 1/omega^2) e, "
        "is v = omega^3 (-q1 - q2 - q3) = -omega^3 e1 - 3 omega^2 e2 - 3 omega e3, so the "
        "error chain e''' = v has the characteristic polynomial s^3 + 3 omega s^2 + "
        "3 omega^2 s + omega^3 = **(s + omega)^3**: a triple pole at -omega (-1 rad/s for "
        "the paper's controller).\n",
        "Rule: each baseline's linearised closed loop has the same dominant pole magnitude "
        "(here equal to its decay rate) omega = 1 rad/s.\n",
        "* `linearizing`: k = (omega^3, 3 omega^2, 3 omega) gives exactly (s + omega)^3. "
        "With the exact model it is the nested controller without its saturations; the two "
        "nominal runs coincide because the saturations never engage on this reference from "
        "this start.",
        "* `sliding_bl`: inside the layer the closed loop is (s + W/phi)(s^2 + lambda2 s + "
        "lambda1); lambda = (omega^2, 2 omega) and W/phi = omega give (s + omega)^3. With "
        "these lambdas sigma = omega^2 q1, so phi = beta omega^2 = 1.5 puts the layer edge "
        "where the nested inner saturation |q1| = beta engages; W = omega phi = 1.5 "
        "rad/s^3 is the reaching rate outside it.",
        f"* `lqr`: the Jacobian of (1) at rest at 0.4 rad has the poles {bw['open_poles']} "
        "(the beam oscillates about the magnetic equilibrium). Every LQR closed loop has "
        "poles of magnitude > 4.5 rad/s, so the magnitude 1 cannot be matched; we match "
        "the decay rate of the slowest pole instead: Q = diag(q1, 0, 0), R = 1 with "
        f"q1 = {bw['q1']:.8g} (by Brent's method, `lqr.matched_weight`) gives the poles "
        f"{bw['lqr_poles']}.",
        "* `super_twisting`: the surface of `sliding_bl`, (s + omega)^2, and the "
        "super-twisting gains of the Lipschitz bound L = phi omega^2 = beta omega^4 = 1.5 "
        "rad/s^4 (k1 = 2 sqrt(L), k2 = 2 L, Moreno and Osorio's condition k2 > L + "
        "2 L^2 / k1^2 with margin L / 2): with sigma = phi S, t = T / omega its loop is the "
        "same for every omega, so it converges from the layer edge phi in a time "
        "proportional to 1 / omega (docs/SUPER_TWISTING.md).",
        "* The paper's `sliding` is not matched (its surface poles are -1.61 and -22.4 and "
        "its reaching law is discontinuous); it is compared as published.\n",
        "Checked symbolically in `tests/test_baselines.py` (characteristic polynomials of "
        "the linearised laws, derived from the controller modules' `law`), and numerically "
        "for the LQR (Riccati gains recomputed from a hand-written Jacobian).\n"]


def _nominal_section(c) -> list[str]:
    L = ["## Nominal run (exact model, continuous time, no voltage limit)\n",
         "Quadrature of the integral of u^2, the same for every controller: the simulator's "
         "RK4-weighted stage average, per step dt (u1^2 + 2 u2^2 + 2 u3^2 + u4^2)/6 over the "
         "four stage inputs (`res.metrics[\"energy\"]`). Peak abs(u) over the logged inputs "
         "(one per step, at its start). Tail: t in [8, 16] s.\n",
         "| controller | status | tail RMS error [rad] | peak abs(u) [V] | "
         "integral u^2 dt [V^2 s] | input jumps > 1 V between steps |",
         "|---|---|---|---|---|---|"]
    for row in c.rows:
        r = c.nominal[row.label]
        u = r["result"].u
        jumps = int(np.sum(np.abs(np.diff(u)) > 1.0))
        L.append(f"| {row.label} | {r['status']} | {_fmt(r['tail_rms'], '.3e')} | "
                 f"{_fmt(r['peak_u'], '.4g')} | {_fmt(r['energy'], '.5g')} | {jumps} of "
                 f"{len(u) - 1} |")
    L.append("")
    L.append("A controller that switches (the paper's sliding mode: the sign(sigma) term, "
             "2 W / p ~ 5-10 V) shows input jumps; its peak abs(u) and integral include them "
             "(figures/compare_input.png).\n")
    L.append("![tracking](../figures/compare_tracking.png)\n")
    L.append("![input](../figures/compare_input.png)\n")
    return L


def _robust_section(c) -> list[str]:
    L = ["## Robustness: model errors, sampled data, abs(u) <= 30 V\n",
         "Tail RMS error [rad] with the controller's model wrong by the given relative error "
         "on one parameter (the plant keeps the paper's values), and abs(u) <= 30 V. Target: "
         f"< {C.TARGET:g} rad; ✗ marks a miss; *sin x1 <= 0*: the beam crossed the zero air "
         "gap (a failure even if the fixed-step simulator completed).\n"]
    heads = ["exact"] + [f"{n} {r * 100:+.0f}%" for n, r in C.PERTURBATIONS]
    for ts in C.SAMPLE_PERIODS:
        L.append(f"### {ts_label(ts)}\n")
        L.append("| controller | " + " | ".join(heads) + " | worst | vs 1e-3 |")
        L.append("|---" * (len(heads) + 3) + "|")
        for row in c.rows:
            rb = c.robust[row.label]
            cells = [_case(rb[("none", 0.0, ts)])] + [_case(rb[(n, r, ts)])
                                                      for n, r in C.PERTURBATIONS]
            worst, verdict = _worst([rb[(n, r, ts)] for n, r in C.PERTURBATIONS]
                                    + [rb[("none", 0.0, ts)]])
            L.append(f"| {row.label} | " + " | ".join(cells) + f" | {worst} | {verdict} |")
        L.append("")
    L += _random_section(c)
    L.append("![robustness](../figures/compare_robustness.png)\n")
    L += _ts_section(c)
    return L


def _random_section(c) -> list[str]:
    """The table of the random combinations: worst, median, how many meet the target."""
    errors = c.errors
    if not len(errors):
        return []
    n = len(errors)
    L = [f"### {n} random combinations: all four model errors at once\n",
         "Each combination draws the relative errors of Ce, m, R and L independently and "
         f"uniformly in [-5 %, +5 %] (seed {C.RANDOM_SEED}, `compare.random_errors`); "
         "abs(u) <= 30 V. Each cell: worst tail RMS [rad] over the combinations that "
         f"completed, the median, how many of the {n} meet the target, and how many stopped "
         "or crossed sin x1 = 0.\n",
         "| controller | " + " | ".join(ts_label(t) for t in C.SAMPLE_PERIODS)
         + " |\n|---" + "|---" * len(C.SAMPLE_PERIODS) + "|"]
    for row in c.rows:
        cells = []
        for ts in C.SAMPLE_PERIODS:
            cases = c.rand[row.label][ts]
            tails = np.array([r["tail_rms"] for r in cases if r["tail_rms"] is not None])
            failed = n - len(tails)
            meets = int(np.sum(tails < C.TARGET))
            worst = f"{tails.max():.2e}" if len(tails) else "--"
            med = f"{np.median(tails):.2e}" if len(tails) else "--"
            verdict = "" if not len(tails) or (failed == 0 and tails.max() < C.TARGET) else (
                f", worst x{tails.max() / C.TARGET:.3g} the target")
            cells.append(f"{worst} (median {med}; {meets}/{n} meet, {failed} failed{verdict})")
        L.append(f"| {row.label} | " + " | ".join(cells) + " |")
    L.append("")
    return L


def _ts_section(c) -> list[str]:
    L = ["### Sampled data: the largest working Ts\n",
         "Exact model, abs(u) <= 30 V, ZOH period scanned; each cell the tail RMS [rad] "
         "(✗: misses 1e-3 rad).\n"]
    grid = (None,) + C.TS_GRID
    L.append("| controller | " + " | ".join("cont." if t is None else f"{t * 1e3:g} ms"
                                            for t in grid) + " | largest Ts |")
    L.append("|---" * (len(grid) + 2) + "|")
    for row in c.rows:
        runs = c.ts[row.label]["runs"]
        cells = []
        for t in grid:
            r = runs[t]
            cells.append("stop" if r["tail_rms"] is None else (
                f"{r['tail_rms']:.1e}" + ("" if r["tail_rms"] < C.TARGET else " ✗")))
        L.append(f"| {row.label} | " + " | ".join(cells) + f" | "
                 f"{_ts_cell(c.ts[row.label]['largest'])} |")
    L.append("")
    return L


def _why_section(c) -> list[str]:
    """Why the controllers miss: the rest point a model error leaves (exact, from the C),
    its first-order F3-bias term, and the measured tail RMS."""
    eps = 0.05
    a2c = PlantParams().alpha2 * math.cos(0.4)
    L = ["## Why they miss: the offset a model error leaves\n",
         "A controller without integral action computes the flat coordinate F3 = alpha1 "
         "x3^2 / sin^2 x1 - alpha2 cos x1 (and h, p) from its model. Regulating at "
         "y = 0.4 rad, the closed loop rests where the true plant is at rest (x2 = 0, "
         "x3 = x3_eq(x1)) and the controller's voltage holds the current (x3' = 0); "
         "`maglev_sym.analysis.steady_state.rest_error` finds that point with Brent's method "
         "on the generated C (controller on its wrong model, true plant). For the "
         "(s + omega)^3 loops the rest condition, to first order in the error eps, is "
         "omega^3 e1 + 3 omega e3^ + (jerk-channel mismatch) = 0 with the F3 bias "
         "e3^ = -eps alpha2 cos x1 for m (alpha2 = m g r / J) and +eps alpha2 cos x1 for Ce "
         "(alpha1; at rest alpha1 x3^2 / sin^2 x1 = alpha2 cos x1), so the F3 term alone "
         "gives **e1 = 3 eps alpha2 cos x1 / omega^2** for m (and -that for Ce), "
         f"alpha2 cos 0.4 = {a2c:.4g} rad/s^2. An error in R or L enters only the jerk "
         "channel, divided by omega^3.\n",
         f"Rest error x1 - 0.4 [rad] for eps = +-{eps * 100:g} % (exact rest point; "
         "*--*: none within 0.3 rad, or the law has a controller state), the F3-bias "
         "formula (for the rows with an omega), and the measured tail RMS on the sine "
         "(continuous time, abs(u) <= 30 V):\n",
         "| controller | error | rest error, exact | F3-bias formula | measured "
         "tail RMS (sine) |", "|---|---|---|---|---|"]

    for row in c.rows:
        g = default_gains(row.controller, default_plant())
        omega = row.omega if row.omega is not None else getattr(g, "omega", None)
        for name, rel in C.PERTURBATIONS:
            if name not in ("m", "Ce") and rel < 0:
                continue  # R and L: one sign is enough for the table
            e = rest_error(row.controller, {name: rel}, omega=row.omega)
            formula = (f"{bias_term(name, rel, omega):+.3e}" if omega is not None
                       and name in ("m", "Ce") and stateless(row.controller) else "--")
            if row.controller == "super_twisting" and name in ("m", "Ce"):
                lam1 = row.gain_overrides.get("lambda1", g.lambda1)
                formula = f"{surface_bias(name, rel, lam1):+.3e}"
            meas = _case(c.robust[row.label][(name, rel, None)])
            L.append(f"| {row.label} | {name} {rel * 100:+.0f} % | "
                     f"{'--' if e is None else f'{e:+.3e}'} | {formula} | {meas} |")
    L.append("")
    L.append("Reading it: for the (s + omega)^3 loops the exact rest error of an m or Ce "
             "error is the F3-bias formula to first order (tests/test_compare.py checks the "
             "first-order coefficient against 3 alpha2 cos x1 / omega^2); at 5 % the paper's "
             "omega = 1 needs an offset far outside the linear range, so the beam swings "
             "through the zero air gap or settles on another branch, and the measured tail "
             "RMS is of the order of the rest error or the run fails. Scaling omega divides "
             "the bias by omega^2 (and the jerk-channel term by omega^3), but no stateless "
             "law removes it: meeting 1e-3 rad with 5 % model errors needs integral action "
             "on e1 (or an estimate of the F3 bias), i.e. a controller with a state.\n")
    L.append("A state is not enough if it integrates the wrong signal: the super-twisting "
             "integral z removes what enters the jerk channel (R, L: sigma' = w + d, z -> -d) "
             "but drives the *model's* sigma = e3^ + lambda2 e2 + lambda1 e1 to zero, and e3^ "
             "carries the F3 bias, so at rest lambda1 e1 = -e3^: **e1 = -+eps alpha2 cos x1 "
             "/ lambda1** for Ce / m (the formula column of its rows; with lambda1 = omega^2 it "
             "is a third of the (s + omega)^3 loops' offset at the same omega).\n")
    return L


def surface_bias(name: str, eps: float, lam1: float, y: float = 0.4) -> float:
    """-e3^ / lambda1: the rest error of a law that drives the model's sigma to zero, for
    a relative error ``eps`` of the model's ``name`` (Ce: e3^ = +eps alpha2 cos y; m: -)."""
    a2c = PlantParams().alpha2 * math.cos(y)
    return {"m": 1.0, "Ce": -1.0}.get(name, 0.0) * eps * a2c / lam1


def document(c) -> str:
    """The Markdown of docs/CONTROLLERS.md."""
    el = c.elapsed
    L = ["# Controllers compared: the registry's controllers and the scaled rows\n",
         f"Every number below is produced by `{COMMAND}` (run by `make demo`; module "
         "`maglev_sym/analysis/compare.py`, text `maglev_sym/reports/compare.py`), which wrote this "
         f"file and `figures/compare_*.png` in {el['total']:.0f} s on {c.workers} threads "
         f"of the project's shared 2-core machine (1-min load average "
         f"{el.get('load', (math.nan,) * 2)[0]:.1f} before, "
         f"{el.get('load', (math.nan,) * 2)[1]:.1f} after: a loaded machine is slower; "
         "nominal, one at a time and the Ts scan "
         f"{el['one_at_a_time']:.0f} s, random combinations {el['random']:.0f} s, region of "
         f"attraction {el['roa']:.0f} s, margins and one sample of delay "
         f"{el.get('margins', math.nan):.0f} s). Setting: the paper's sine reference 0.4 + 0.1 "
         "sin(pi t / 4), start at the equilibrium current x0 = (0.4, 0, 5.4655), 2 periods "
         "(16 s), RK4 with dt = 1 ms, generated C simulator. `--full` maps the region of "
         f"attraction on the {C.ROA_GRID_FULL[0]} x {C.ROA_GRID_FULL[1]} grid of `make sweeps`."
         "\n"]
    L += _comparison_table(c)
    L += _controllers_table(c)
    L += _bandwidth_section()
    L += _nominal_section(c)
    L += _robust_section(c)
    L += compare_section(c)
    L += _why_section(c)
    L.append("## Voltage limit in the design\n")
    L.append("The region of states around the reference from which the nested controller "
             "provably never needs more than u_max (u = (v - h)/p with v bounded by the "
             "saturation levels; the largest sublevel set of V = q^T q / 2 inside it), its "
             "derivation, the radii for u_max = 30, 40, 60 V at omega = 1 and at the scaled "
             "omega, and the closed-loop check (runs started inside never exceed u_max "
             "unclipped) are in docs/SWEEPS.md, \"Voltage limit in the design\" "
             "(`make sweeps`).\n")
    return "\n".join(L) + "\n"
