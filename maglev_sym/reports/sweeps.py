"""Markdown of the sweep analyses (``docs/SWEEPS.md``).

``maglev-sym sweeps`` (``make sweeps``, :mod:`maglev_sym.cli.sweeps`) runs the analyses
of :mod:`maglev_sym.analysis.sweeps`, draws :mod:`.sweep_figures` and writes the text
rendered here. Every number in ``docs/SWEEPS.md`` is computed by that run.
"""

from __future__ import annotations

import numpy as np

from ..analysis.steady_state import first_order
from ..analysis.sweeps import (
    CLASSES,
    MERGE,
    PLANT_ERR,
    T_BEZIER,
    T_SINE,
    TAIL,
    TOL_LOOSE,
    TOL_STRICT,
    CriticalCurrent,
    RegionOfAttraction,
    Robustness,
    SampledData,
    Throughput,
    bridged,
    intervals,
    tracks,
)
from ..runtime.parameters import PAPER_PLANT, SlidingGains
from ..spec.status import Status
from ..studies.experiments import PAPER_X0
from .sweep_figures import LABELS, pct
from .voltage import voltage_markdown

__all__ = ["roa_markdown", "critical_current_markdown", "robustness_markdown",
           "voltage_markdown",
           "sampled_data_markdown", "throughput_markdown", "HOWTO", "header"]


def fmt_intervals(iv, unit="A", nd=2) -> str:
    """``[a, b] A, ...`` (``none`` if empty)."""
    if not iv:
        return "none"
    return ", ".join(f"[{a:.{nd}f}, {b:.{nd}f}] {unit}" if a != b else f"{a:.{nd}f} {unit}"
                     for a, b in iv)


def fmt_counts(c: dict) -> str:
    """``3 zero_current, 1 blowup`` (``none`` if empty)."""
    return ", ".join(f"{v} {k}" for k, v in c.items()) if c else "none"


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


def robustness_markdown(r: Robustness) -> list[str]:
    """The robustness section."""
    md = []
    say = md.append
    cfgs, levels, oat, d, mc = r.configs, r.levels, r.oat, r.deltas, r.mc
    mc_res, oat_res, omega_sine = r.mc_res, r.oat_res, r.omega_sine
    say("## Robustness to plant-parameter error (nominal controller)")
    say("")
    say(f"The simulated plant's Ce, m, L and R are perturbed, the controller keeps the "
             f"nominal values. Sinusoidal reference, {T_SINE:g} s. Starts: *on reference* = "
             f"(0.4, 0, {r.i_eq04:.4f} A), at rest on the reference; *x1(0)=-0.1 eq.* = "
             f"(-0.1, 0, {r.i_eq:.4f} A), the paper's angle with the equilibrium current; "
             f"the time-scaled nested controller (omega = {omega_sine:.2f}, the smallest whose "
             "continuous-time run tracks by this report's definition, tail RMS e < "
             f"{TOL_STRICT:g} rad; docs/REPRODUCTION.md's thresholds use the final error) "
             "from the paper's x0 (-0.1, 0, 0.5). Monte Carlo: "
             f"{mc} plants per level, the four errors independent and uniform in +/- level "
             "(same seed at every level: level 2l scales the draws of level l). Figures: "
             "`figures/sweep_robustness_rate.png`, `sweep_robustness_error.png`, "
             "`sweep_robustness_oat.png`.")
    say("")
    say(f"Share of runs that track, RMS e over the last {TAIL['sine']:g} s < "
             f"{TOL_LOOSE:g} rad (< {TOL_STRICT:g} rad in parentheses); median of that RMS "
             "over the completed runs:")
    say("")
    say("| start / controller | " + " | ".join(f"+/-{100 * lv:g} %" for lv in levels) + " |")
    say("|---|" + "---|" * len(levels))
    for name, *_ in cfgs:
        cells = []
        for lv in levels:
            t = mc_res[name, lv]
            n = len(t["status"])
            done = t["status"] == 0
            med = f"{np.median(t['tail_rms_error'][done]):.1e}" if done.any() else "-"
            cells.append(f"{pct(tracks(t, TOL_LOOSE).sum(), n)} "
                         f"({pct(tracks(t, TOL_STRICT).sum(), n)}); med {med}")
        say(f"| {name} | " + " | ".join(cells) + " |")
    say("")
    # the starts that cross x1 = 0: with the plant's L perturbed (every Monte Carlo plant)
    # the crossing is singular (the term k x2 cot x1 (L_c / L - 1)) and the run stops there
    gap = Status.ERR_SINGULAR
    shares = []
    for name, *_ in cfgs:
        st = np.concatenate([mc_res[name, lv]["status"] for lv in levels])
        if np.count_nonzero(st == gap):
            shares.append(f"{name} {pct(np.count_nonzero(st == gap), st.size)}")
    if shares:
        say("Runs that cross x1 = 0 meet a singular crossing when the controller's inductance "
            "is not the plant's (the term k x2 cot x1 (L_c / L - 1) of the regular form, "
            "docs/C_CONTRACT.md): the simulator stops them with zero_air_gap, at every dt, "
            "instead of stepping over the singularity as the x3 form did. Share of the Monte "
            "Carlo runs (all levels) stopped so: " + "; ".join(shares) + ".")
        say("")
    say(f"One parameter at a time (grid {len(d)} values in +/-{100 * max(oat):g} %): the "
             f"largest relative error, on both sides, up to which every grid value still "
             f"tracks with tail RMS e < {TOL_LOOSE:g} rad:")
    say("")
    say("| start / controller | " + " | ".join(PLANT_ERR) + " |")
    say("|---|" + "---|" * len(PLANT_ERR))
    i0 = int(np.flatnonzero(d == 0.0)[0])
    for name, *_ in cfgs:
        cells = []
        for p in PLANT_ERR:
            ok = tracks(oat_res[name, p], TOL_LOOSE)
            if not ok[i0]:
                cells.append("fails at 0")
                continue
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

            cells.append(f"{side(lo, i0 - 1)} / {side(hi, i0 + 1)}")
        say(f"| {name} | " + " | ".join(cells) + " |")
    say("")
    # why: the static offset a model error leaves in the linear error chain
    on_ref = {c: name for name, c, start, *_ in cfgs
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


def sampled_data_markdown(s: SampledData) -> list[str]:
    """The sampled-data section."""
    md = []
    say = md.append
    Ts, U, rows, limits = s.Ts, s.U, s.rows, s.limits
    omega_sine, omega_bezier = s.omega_sine, s.omega_bezier
    say("## Sampled-data limits: sample period and voltage limit")
    say("")
    say(f"Grid: Ts in {{continuous, {', '.join(f'{1e3 * v:g}' for v in Ts[1:])}}} ms "
             f"(zero-order hold, a multiple of the RK4 step dt = 1 ms) x u_max in "
             f"{{none, {', '.join(f'{v:g}' for v in U[1:])}}} V; references: rest-to-rest "
             f"Bezier ({T_BEZIER:g} s) and sinusoid ({T_SINE:g} s). Starts: the paper's "
             f"angle with the equilibrium current (-0.1, 0, {s.i_eq:.4f} A), the "
             f"time-scaled nested controller from the paper's x0 with its smallest working "
             f"omega (continuous time, tail RMS e < {TOL_STRICT:g} rad: sine "
             f"{omega_sine:.2f}, Bezier {omega_bezier:.2f}; the paper's nested "
             f"controller (omega = 1) from x0 = (-0.1, 0, 0.5) stops even in continuous "
             f"time), and, for the sinusoid, at rest on the reference (0.4, 0, "
             f"{s.i_eq04:.4f} A). Figure: `figures/sweep_sampled_data.png`.")
    say("")
    say("Because tracking is not monotonic in Ts (some periods fail between working "
             "ones), a limit is the end of the *contiguous* range: the largest Ts such that "
             "every grid Ts up to it tracks (no voltage limit), and the smallest u_max such "
             "that every grid u_max above it tracks (continuous-time control). Tracks: "
             f"completed and RMS e over the last {TAIL['bezier']:g} s (Bezier: the rest "
             f"phase after the transition) or {TAIL['sine']:g} s (sinusoid) below "
             f"{TOL_LOOSE:g} rad ({TOL_STRICT:g} rad in parentheses). The last column re-runs "
             f"the {TOL_LOOSE:g}-rad Ts limit as a full trajectory (simulate()) and gives "
             "max abs(e) over the same window.")
    say("")
    say(f"| start / controller | reference | largest Ts, {TOL_LOOSE:g} ({TOL_STRICT:g}) | "
             f"smallest u_max, {TOL_LOOSE:g} ({TOL_STRICT:g}) | peak abs(u) unlimited | "
             "max abs(e) over the window at the Ts limit |")
    say("|---|---|---|---|---|---|")
    for (name, ref), lim in limits.items():
        om = next(o for n, _, _, o in rows if n == name)
        conf = s.confirm.get((name, ref), "-")
        if isinstance(conf, float):
            conf = f"{conf:.2e} rad"
        elif conf != "-":
            conf = f"stopped ({conf})"
        om_txt = f" (w = {om[ref]:.2f})" if om else ""

        def f_ts(v):
            if v is None:
                return "none"
            end = " (grid end)" if v == Ts[-1] else ""
            return "continuous only" if v == 0 else f"{1e3 * v:g} ms{end}"

        def f_u(v):
            if v is False:
                return "none"
            end = " (grid end)" if v == U[-1] else ""
            return "no limit only" if v is None else f"{v:g} V{end}"

        say(f"| {name}{om_txt} | {ref} | {f_ts(lim['Ts'][TOL_LOOSE])} "
                 f"({f_ts(lim['Ts'][TOL_STRICT])}) | {f_u(lim['U'][TOL_LOOSE])} "
                 f"({f_u(lim['U'][TOL_STRICT])}) | {lim['peak']:.3g} V | {conf} |")
    say("")
    say("Reading the table: a voltage limit below the unlimited run's peak abs(u) "
             "clips the linearizing input, and the limit at which tracking is lost sits near "
             "that peak; the rest-to-rest reference and the starts at x1(0) = -0.1 cross "
             "x1 = 0, a crossing that is removable in continuous time but not under a "
             "zero-order hold (the held voltage cannot bring the current to zero exactly "
             "with the gap, see tests/test_simulation.py); the start on the reference "
             "separates that effect from the sample period itself.")
    say("")
    return md


def throughput_markdown(tp: Throughput) -> list[str]:
    """The throughput section."""
    md = []
    say = md.append
    n, reps, steps, cases = tp.n, tp.repeats, tp.steps, tp.cases
    rates, cpu_rate, over = tp.rates, tp.cpu_rate, tp.overhead
    load0, load1 = tp.load_before, tp.load_after
    best = {k: max(v) for k, v in rates.items()}
    b1 = best[cases[0][0]]
    say("## Throughput")
    say("")
    say(f"Benchmark: {n} runs of the nested controller on the sinusoid, {T_SINE:g} s at "
             f"dt = 1 ms ({steps} RK4 steps, 4 controller and 4 plant evaluations each), all "
             f"completing; {reps} interleaved repeats. Machine: {tp.cores} cores "
             f"({tp.machine}), shared with other jobs: 1-min load average "
             f"{load0:.2f} before and {load1:.2f} after the benchmark, so the wall-clock "
             "rates are lower bounds (best = least disturbed repeat). Every backend and "
             "repeat gave the identical table.")
    say("")
    say("| backend | runs/s, best | runs/s, median | x 1 worker (best) | RK4 steps/s, best "
             "| setup per call (pool or cluster start), s | runs per CPU-second |")
    say("|---|---|---|---|---|---|---|")
    for name, _ in cases:
        cr = f"{max(cpu_rate[name]):.0f}" if cpu_rate[name] else "-"
        say(f"| {name} | {best[name]:.0f} | {np.median(rates[name]):.0f} | "
                 f"{best[name] / b1:.2f} | {best[name] * steps:.3g} | "
                 f"{max(0.0, float(np.median(over[name]))):.2f} | {cr} |")
    say("")
    best2 = max(best[k] for k, _ in cases[1:])
    say(f"The last column (thread backends: CPU time of the process) is the cost of the "
             f"C itself, largely independent of the load: about {1e6 / max(cpu_rate[cases[0][0]]):.0f} "
             f"us per run of {steps} steps. The ctypes call releases the GIL, so threads use "
             "both cores when both are free; processes and Dask workers add a start-up "
             "cost per call (and a spawn per worker). At the best 2-worker rate measured, a "
             f"million such runs take {1e6 / best2 / 60:.0f} min here; runs that stop early "
             "are cheaper. On a real cluster use `--scheduler ADDRESS` (each worker needs "
             "maglev_sym and a C compiler; the library is built on first use).")
    say("")
    return md


HOWTO = """## Running your own sweep

```sh
# region of attraction of both controllers on a 41 x 41 grid, 2 local workers
.venv/bin/python -m maglev_sym sweep --controller nested sliding --reference sine \\
    --vary x1_0=lin:-0.6,1.0,41 --vary x3_0=lin:0,10,41 --tail 8 --out roa.csv
# 500 random plants (+/-10 % on m and R) for the nested controller, on a Dask cluster
.venv/bin/python -m maglev_sym sweep --vary x1_0=0.4 --vary x3_0=equilibrium \\
    --vary plant.m=uniform:-0.1,0.1 --vary plant.R=uniform:-0.1,0.1 --samples 500 --seed 1 \\
    --scheduler tcp://HOST:8786 --out robust.csv
# re-run a sweep from its sidecar (same table, any backend or chunking)
.venv/bin/python -m maglev_sym sweep --spec robust.json --out again.csv
```

`roa.csv` has one row per run (inputs, then status, stop_reason, outcome, final_error,
rms_error, max_abs_u, energy, t_stop, tail_rms_error), `roa.json` the definition, the
backend and the versions. In Python: `maglev_sym.sweeps.Sweep`, `run_sweep`, `read_csv`
(see the module docstring). Ctrl-C stops a sweep cleanly: finished runs are written,
the rest are marked `not_run`, exit status 130.
"""


def header(size, args, n_runs, t_sim, wall) -> str:
    """The first paragraphs of SWEEPS.md: how it was generated, what an outcome is."""
    return "\n".join([
        "# Sweeps: region of attraction, robustness, sampled-data limits",
        "",
        f"Generated by `python -m maglev_sym.reports.sweeps{' --full' if size == 'full' else ''}` "
        f"(`make sweeps{'-full' if size == 'full' else ''}`; size **{size}**): {n_runs} closed-loop "
        f"runs on the generated C (`maglev_simulate_batch`, RK4, dt = 1 ms; each run also "
        f"simulated to the start of its steady-state window, see below) through "
        f"`maglev_sym.sweeps` on the {args.backend} backend, {t_sim:.0f} s of simulation, "
        f"{wall:.0f} s in all with the throughput benchmark. Every number below comes from "
        "that run. Paper's parameters and gains unless stated; `python -m maglev_sym sweep` "
        "runs any of these sweeps from the command line (CSV + JSON; `--tables DIR` here saves "
        "every table).",
        "",
        "Outcome of a run: *tracked* = completed the horizon and the RMS tracking error over "
        f"the steady-state window -- the last {TAIL['sine']:g} s of the sinusoid (its last "
        f"period; analysis/tracking.py), the last {TAIL['bezier']:g} s of the rest-to-rest "
        "run (after the transition ends at 7 s) -- is below the tolerance (a single final "
        "sample misleads: under a zero-order hold it can be small by chance while the error "
        "oscillates); *large error* = completed with a larger error (this includes "
        "trajectories that diverge without tripping a stop, e.g. with a voltage limit); "
        "otherwise the simulator's stop reason (`maglev_sym.runtime.simulation.STOP_REASONS`).",
        "",
    ])
