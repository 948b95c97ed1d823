"""``make bench``'s report: docs/BENCHMARKS.md from the measurements of run.py.

One job: turn the measured context (``ctx``, built by :func:`run.main`) into the report's
markdown, one function per section; the speed summary at its top (:func:`summary`) is what
the README used to carry between markers.
"""

from __future__ import annotations

import re
from pathlib import Path

from bench_cases import (
    ANCHOR,
    CASES,
    GEN,
    GLIBC_SINCOS_SHORT,
    HERE,
    ISSUE_BASELINE_RATE,
    ISSUE_TARGET_RATE,
    MODEL_LABELS,
    MODELS,
    X0,
)

from maglev_sym.files.atomic_io import atomic_write_text

__all__ = ["CHECK_HELPERS", "check_comments", "compare_text", "summary", "write_report"]


def compare_text(path: Path) -> str:
    """The last summary of ``benchmarks/compare_builds.py`` (committed with the report)."""
    return path.read_text().strip() if path.exists() else "(not run)"


def summary(ctx: dict) -> str:
    """The speed summary at the top of the report: the numbers of this run."""
    cg, bt, (fc, _, fcmin, _) = ctx["cg"], ctx["batch"], ctx["fixed"]
    names = list(dict.fromkeys(k[0] for k in bt))
    me = names[0]

    def row(impl, model):
        return " | ".join(f"{cg[impl, c, r, model]:,.0f}" if (impl, c, r, model) in cg else ""
                          for c, r in CASES)
    L = [f"| RK4 step, 10 s run, x0 = {X0}, dt = 1 ms | nested, sine | sliding, sine | "
         "nested, Bezier | sliding, Bezier |", "|---|---|---|---|---|",
         "| generated simulator on main ffb329f (issue #12's measurement) | 4,365 | 4,165 | | |"]
    for model in MODELS["gen"]:
        L.append(f"| generated simulator, now ({MODEL_LABELS[model]}) | {row('gen', model)} |")
    for model in MODELS["lean"]:
        L.append(f"| lean hand-written loop (`hw_simulate_lean`), {MODEL_LABELS[model]} | "
                 f"{row('lean', model)} |")
    libm = ctx["cg_libm"]

    def worst(model):
        return max(CASES, key=lambda cr: cg[("gen", *cr, model)])

    def vs_lean(model):
        return ", ".join(f"{c} {cg['gen', c, r, model] / cg['lean', c, r, model]:.2f}"
                         for c, r in CASES if ("lean", c, r, model) in cg)
    wn, wm = worst("nominal"), worst("mismatch")
    n_max, m_max = cg[("gen", *wn, "nominal")], cg[("gen", *wm, "mismatch")]
    (g_n, _, n_n), (g_s, _, n_s) = ctx["wall"]["nested"], ctx["wall"]["sliding"]
    L += ["", f"Nominal (the issue's scenario), every loop is at most {n_max:,.0f} "
          f"instructions per step (the issue's 1,400: {'met' if n_max <= 1400 else 'not met'}"
          f"; generated / lean, sine: {vs_lean('nominal')}).  With the controller's m 10 % "
          f"off (L exact), at most {m_max:,.0f} ({wm[0]}, {wm[1]}: "
          f"{'within' if m_max <= 1400 else 'over'} 1,400; its excess over the nominal loop, "
          f"{m_max - cg[('gen', *wm, 'nominal')]:+,.0f}, is "
          f"{libm[('gen', *wm, 'mismatch')] - libm[('gen', *wm, 'nominal')]:+,.0f} in libm's "
          "sincos on the biased trajectory of that model error; generated / lean, sine: "
          f"{vs_lean('mismatch')}); with the inductance off as well, the general kernel "
          "carries the crossing's mismatch term and its check (the sections below say where "
          "each step's instructions go).  From the same run "
          f"(load {ctx['load']} at the start): wall time generated / lean "
          f"{g_n / n_n:.2f} nested, {g_s / n_s:.2f} sliding; batch {bt[me, 1]:,.0f} sims/s on "
          f"one thread (median of {ctx['batch_reps']} reps)"
          + (f", {bt[me, 1] / bt[names[1], 1]:.2f}x {names[1]} in the same run (the issue's "
             f"7,000 was {ISSUE_TARGET_RATE / ISSUE_BASELINE_RATE:.2f}x its {names[1]} "
             "measurement)" if len(names) > 1 else "")
          + f"; 2-thread efficiency {ctx['scaling']['batch'][0]:.0%} (the median of "
          f"{ctx['scaling_reps']} back-to-back pairs; a pure-arithmetic loop: "
          f"{ctx['scaling']['spin'][0]:.0%}, the machine's own; the issue's 90 %); "
          f"`simulate()`'s fixed cost {fc * 1e6:.1f} us median, "
          f"{fcmin * 1e6:.1f} us minimum at t_final = 0.01 s (the issue's 30 us); "
          f"`make codegen` {ctx['codegen'][0]:.1f} s wall, the best of "
          f"{ctx['codegen_reps']} (median {ctx['codegen'][2]:.1f} s; the issue's 10 s)."]
    sim = ctx["sim"]
    (label, here), *base = sim["compile"].items()
    size = sim["sizes"][label]["maglev_sim.c"][0]
    L[-1] += (f"  `generated/maglev_sim.c`: {size / 1000:,.1f} kB, its -O2 compile "
              f"{here[0]:.1f} s user CPU (the best of {sim['reps']})" + "".join(
                  f"; {b}: {sim['sizes'][b]['maglev_sim.c'][0] / 1000:,.1f} kB, "
                  f"{v[0]:.1f} s in the same run" for b, v in base)
              + " (issue 23's targets: 160 kB, 7 s).")
    return "\n".join(L)



#: the generated loop's per-stage helpers whose comments say what they check and why
CHECK_HELPERS = ("check", "crossed", "gap_crossed", "stage_status")


def check_comments(sim_c: Path) -> list[str]:
    """The comment of each per-stage check helper of the generated loop (its first
    definition in ``sim_c``), as one line each: the report quotes the generated C."""
    text = sim_c.read_text()
    out = []
    for name in CHECK_HELPERS:
        m = re.search(r"/\*((?:(?!\*/).)*)\*/\s*static inline int maglev_sim_" + name + r"\(",
                      text, re.S)
        if m is None:
            raise ValueError(f"{sim_c}: no comment before maglev_sim_{name}")
        words = " ".join(line.strip().lstrip("*").strip() for line in m.group(1).splitlines())
        out.append(f"- `maglev_sim_{name}`: {words.strip()}")
    return out


def _head(ctx: dict) -> list[str]:
    """Title, machine, load and the summary."""
    return ["# Benchmarks", "",
            "Written by `make bench` (`benchmarks/run.py`); every number below is measured "
            "by that run.", "",
            "Machine: " + ", ".join(f"{k} {v}" for k, v in ctx["machine"].items()
                                    if isinstance(v, str)), "",
            f"Load average (1, 5, 15 min) at the start: {ctx['load']}, at the end: "
            f"{ctx['load_end']} (2 cores; wall times and sims/s are only meaningful on an idle "
            "machine; instruction counts do not depend on load).", "",
            "## Summary", "", summary(ctx), ""]


def _budget(ctx: dict) -> list[str]:
    """The generated loop's counts against ``benchmarks/budget.json``."""
    cg, bud = ctx["cg"], ctx["budget"]
    tol = bud["tolerance"]
    # a Bezier run's per-step count depends on the horizon: compare equal step counts only
    same_steps = ctx["cg_steps"] == bud["steps"]
    L = ["### Against the budget", "",
         f"`benchmarks/budget.json` ({bud['steps']:,} steps; `tests/test_perf_budget.py` fails "
         f"above budget + {tol:.0%}; this run: {ctx['cg_steps']:,} steps):", "",
         "| case | measured | budget | measured / budget - 1 | |", "|---|---|---|---|---|"]
    for case in sorted(bud["per_step"]):
        c, r, *m = case.split("/")
        got, b = cg["gen", c, r, m[0] if m else "nominal"], bud["per_step"][case]
        ok = ("within" if got <= b * (1 + tol) else "OVER") if same_steps else "n/a"
        L.append(f"| {case} | {got:,.1f} | {b:,} | {got / b - 1:+.2%} | {ok} |")
    return L + [""]


def _simulator(ctx: dict) -> list[str]:
    """The generated simulator: its size, its compile time and its trajectories, against
    the baseline commit's (issue 23: one loop body per shape)."""
    sim = ctx["sim"]
    base, sizes, comp = sim["baseline"], sim["sizes"], sim["compile"]
    L = [f"## The generated simulator: size, compile time, trajectories (against {base})", "",
         "The continuous-time loop is one body (`maglev_sym/codegen/templates/sim_loop.c.in`),"
         " instantiated once per controller and model by an always-inline function of the "
         "controller's stage kernel, its checks and its number of states; the reference is "
         f"chosen at run time.  {base} had one specialised copy of the loop per controller, "
         "reference and model.", "",
         "| file | " + " | ".join(sizes) + " |", "|---|" + "---|" * len(sizes)]
    for name in next(iter(sizes.values())):
        L.append(f"| `generated/{name}` | " + " | ".join(
            f"{v[name][0] / 1000:,.1f} kB, {v[name][1]:,} lines" for v in sizes.values()) + " |")
    L += ["", f"Compile time of `generated/maglev_sim.c` with the library's flags "
          f"(`{sim['flags']}`, {sim['cc']}), user CPU seconds (`RUSAGE_CHILDREN`), "
          f"{sim['reps']} compiles of each, alternating; load average {sim['load'][0]} before, "
          f"{sim['load'][1]} after (CPU time grows with the load of this shared 2-core VM: "
          "compare the two columns of one run):", "",
          "| | " + " | ".join(comp) + " |", "|---|" + "---|" * len(comp),
          "| best | " + " | ".join(f"{v[0]:.2f} s" for v in comp.values()) + " |",
          "| median | " + " | ".join(f"{v[1]:.2f} s" for v in comp.values()) + " |",
          "| all | " + " | ".join(", ".join(f"{x:.2f}" for x in v[2]) for v in comp.values())
          + " |", "",
          f"Trajectories: `benchmarks/compare_builds.py --baseline {base}` "
          f"(`benchmarks/compare_builds_issue23.txt`): " + sim["compare"], ""]
    return L


def _callgrind(ctx: dict) -> list[str]:
    """Instructions per RK4 step: the table and where the model error's cost goes."""
    cg = ctx["cg"]
    L = ["## Instructions per RK4 step (callgrind)", "",
         f"`benchmarks/cg_driver.c`, x0 = {X0}, dt = 1 ms, controller at every RK4 stage, logs "
         f"on, build.py's flags (-O2); (Ir({ctx['cg_steps']:,} steps) - Ir(0 steps)) / "
         f"{ctx['cg_steps']:,}; in parentheses, the part spent in libm (sin, cos).  Models: "
         "*nominal*: the controller's model is the plant (the generated loop's nominal "
         "kernels); *m 10 % off*: its m is 10 % heavier, its L exact (the exact_l kernels); "
         "*m 10 % off, L 1e-9 off*: the same with L 1e-9 relative off as well (the general "
         "kernels, with the mismatch term of the crossing; the same trajectory to ~1e-9).  "
         "Hand-written: `hw_simulate` of `benchmarks/handwritten.c` (sine "
         "only; the reference at every stage); lean: its `hw_simulate_lean`, the best loop we "
         "could write (parameters checked and combined once per run, reciprocals included: "
         "two divisions per stage; the reference's sin/cos advanced by angle addition and "
         f"evaluated afresh every {ANCHOR} steps, as the generated loop; one sincos per stage "
         "shared by controller and plant; component loops written out; it computes the "
         "plant's and the controller's model terms separately also when they are equal, "
         "where the generated loop has a nominal kernel).  About 4 of the 4.03 sincos per "
         "step are libm's (~117 instructions each, ~470 per step).  Budget: "
         "`benchmarks/budget.json`, checked by `tests/test_perf_budget.py`.", "",
         "| loop | model | nested, sine | sliding, sine | nested, Bezier | sliding, Bezier |",
         "|---|---|---|---|---|---|"]
    libm, sh = ctx["cg_libm"], ctx["sincos_share"]
    for impl, label in (("gen", "generated `maglev_simulate`"), ("hw", "hand-written"),
                        ("lean", "hand-written, lean")):
        for model in MODELS[impl]:
            cells = [f"{cg[k]:,.0f} ({libm[k]:,.0f})" if (k := (impl, c, r, model)) in cg
                     else "--" for c, r in CASES]
            L.append(f"| {label} | {MODEL_LABELS[model]} | " + " | ".join(cells) + " |")

    def extra(model):
        return ", ".join(
            f"{c}/{r} {cg['gen', c, r, model] - cg['gen', c, r, 'nominal']:+,.0f} "
            f"({libm['gen', c, r, model] - libm['gen', c, r, 'nominal']:+,.0f} in libm)"
            for c, r in CASES)
    L += ["", "Over the nominal loop, the model error costs (per step): with L exact "
          f"{extra('mismatch')}; with L off as well {extra('mismatch_l')}.  The kernel's "
          "share is the controller's model terms that the nominal kernel merges with the "
          "plant's (the same values there); the general kernel adds the crossing's mismatch "
          "term k x2 cot x1 (L_c / L - 1) and its flag.  libm's share is not the code's: "
          "glibc's sincos costs depend on the argument, and the runs with the model error "
          "follow another trajectory (the nested law settles at a biased angle, mostly beyond "
          f"the short path |x1| < {GLIBC_SINCOS_SHORT}); share of the logged steps beyond it, "
          "nominal / m 10 % off: " + ", ".join(
              f"{c}/{r} {sh[c, r, 'nominal']:.0%} / {sh[c, r, 'mismatch']:.0%}"
              for c, r in CASES) + "."]
    return L


def _checks(ctx: dict) -> list[str]:
    """What the generated loop checks, quoted from the generated C."""
    L: list[str] = []
    L += ["", "## What the generated loop checks, and where", "",
          "Once per run (`maglev_simulate`): the ids, dt, n_steps and hold; every parameter "
          "vector against its declared constraints (finite, positive, the gains' and the "
          "reference's relations: the status the checked API would give, reported at the "
          "first evaluation); the model the loop runs (nominal, exact_l or general); x0 off "
          "the gap (k = x_n / G must be formed).  At every stage, because each stage "
          "evaluates a new state, time and input, so any of them can fail there: the "
          "reference's status at its time (a carried-over value is not re-evaluated), the "
          "state (finite, |x| <= BLOWUP), the kernel's guard and outputs and the crossings "
          "since the step's start, in the order of the C helpers, whose comments (quoted "
          "from generated/maglev_sim.c) say what each tests and why:", ""]
    L += check_comments(GEN / "maglev_sim.c")
    return L


def _wall(ctx: dict) -> list[str]:
    """Wall time of the three loops, interleaved."""
    wall = ctx["wall"]
    L: list[str] = []
    L += ["", "## Wall time, interleaved in one process", "",
          f"One run of {ctx['wall_steps']:,} steps (sine, nominal), the three loops in one "
          "shared library, called round-robin; medians.", "",
          "| controller | generated | hand-written | lean | generated / lean |",
          "|---|---|---|---|---|"]
    for c, (g, h, n) in wall.items():
        L.append(f"| {c} | {g * 1e3:.3f} ms | {h * 1e3:.3f} ms | {n * 1e3:.3f} ms "
                 f"| {g / n:.2f} |")
    return L


def _changes(ctx: dict) -> list[str]:
    """The deliberate changes of results, with their comparisons."""
    L: list[str] = []
    L += ["", "## Deliberate changes of results", "",
          "The generated continuous-time loop is not bitwise today's (the commit before "
          "issue 12's second pass): (1) the stage kernels group the parameter-only factors of "
          "each product and terms of each sum into one value computed once per run (a division "
          "by a parameter becomes a multiplication by its reciprocal: 4 divisions per stage "
          "instead of 13); (2) the Bezier reference is evaluated as polynomials in the clamped "
          "normalised time in Horner form with coefficients computed once per run (outside "
          "[t_i, t_f) its values at the bound, computed once per run: the same bits as an "
          "evaluation there); (3) stage 4's time is the next step's, (step + 1) dt, instead "
          "of t + dt (1 ulp at most), so its reference is always carried over; (4) the sine "
          "reference's (sin, cos) is advanced from step to step by angle addition and "
          f"evaluated afresh every {ANCHOR} steps.  Each changes the rounding of an evaluation, "
          "not the formulas.  `benchmarks/compare_builds.py` runs 300 closed loops (every "
          "controller, both references, five initial states, nominal and mismatched model, "
          "continuous, voltage-limited and ZOH, 8 s) on both builds: "
          + compare_text(HERE / "compare_builds_issue12.txt"), "",
          "The regular form of the crossing (issue 13, item 6; docs/C_CONTRACT.md) changes "
          "results deliberately: the continuous-time loops integrate k = x3 / sin x1 instead "
          "of x3, so RK4 discretises the same vector field in other coordinates (its "
          "truncation error changes: O(h^4) where the law is smooth, O(h) at the sliding "
          "mode's sign switching and where the voltage clip engages), and a crossing of the "
          "zero gap is a regular point (linearizing laws with the exact inductance) or a "
          "stop (zero_air_gap: the LQR, a mismatched inductance, the ball).  "
          "`benchmarks/compare_builds.py --baseline <the commit before>` now runs 420 closed "
          "loops (seven controllers): " + ctx["compare"], "",
          "The exact_l kernels (a controller model with the plant's inductance, other "
          "parameters off: the mismatched runs of `compare_builds.py`, m 10 % off) compute the "
          "general kernel's value at L_c = L with the mismatch term absent instead of "
          "multiplied by zero, and fold the controller's L with the plant's in the grouped "
          "parameters: rounding changes, not formulas; row 0 of the state log is x0 itself "
          "(it was k sin x1(0), x0's current to 1 ulp).  `benchmarks/compare_builds.py "
          "--baseline <the commit before> --out benchmarks/compare_builds_exact_l.txt`: "
          + compare_text(HERE / "compare_builds_exact_l.txt"), ""]
    return L


def _misc(ctx: dict) -> list[str]:
    """simulate()'s fixed cost, batch throughput, scaling, codegen time."""
    cg = ctx["cg"]
    L: list[str] = []
    fc, fc0, fcmin, fc0min = ctx["fixed"]
    bt = ctx["batch"]
    names = list(dict.fromkeys(k[0] for k in bt))
    L += ["## simulate(), batch, codegen", "",
          f"- `simulate(\"nested\", \"sine\", t_final=0.01)` (10 steps): {fc * 1e6:.1f} us "
          f"median ({fcmin * 1e6:.1f} us min); t_final = 0: {fc0 * 1e6:.1f} us "
          f"({fc0min * 1e6:.1f} us min).",
          f"- `maglev_simulate_batch`, {ctx['batch_n']:,} runs of 1 s (nested, sine), the "
          f"libraries' runs interleaved, {ctx['batch_reps']} reps; medians: " + "; ".join(
              f"{nm}: {bt[nm, 1]:,.0f} sims/s on one thread, {bt[nm, 2]:,.0f} on two "
              f"({bt[nm, 2] / (2 * bt[nm, 1]):.0%} efficiency)" for nm in names) + ".",
          "- The best rep of each: " + "; ".join(
              f"{nm}: {bt[nm, 1, 'best']:,.0f} sims/s on one thread, {bt[nm, 2, 'best']:,.0f} "
              f"on two ({bt[nm, 2, 'best'] / (2 * bt[nm, 1, 'best']):.0%} efficiency)"
              for nm in names) + ".  The speed of this VM drifts by up to 2x within minutes "
          "(the same binary's rate moves between reps), so a ratio of medians (or of bests) "
          "taken over reps minutes apart is not a measurement of scaling.",
          f"- 2-thread efficiency as a ratio of neighbours (`benchmarks/scaling.c`, C threads, "
          f"{ctx['scaling_reps']} reps, each rep the same work on one thread and then split on "
          "two, back to back, so that the VM's drift cancels; the median of the reps' "
          "efficiencies, their range in parentheses): " + "; ".join(
              f"{label} {sc[0]:.0%} ({sc[1]:.0%} to {sc[2]:.0%})" for label, sc in (
                  (f"`maglev_simulate_batch` ({ctx['scaling_n']:,} runs of 1 s, nested, sine)",
                   ctx["scaling"]["batch"]),
                  ("a pure-arithmetic loop (8 independent multiply-add chains, no memory "
                   "traffic: the machine's own scaling)", ctx["scaling"]["spin"]))) + "."]
    if len(names) > 1:
        L.append(f"- this commit / {names[1]}: {bt[names[0], 1] / bt[names[1], 1]:.2f}x on one "
                 f"thread, {bt[names[0], 2] / bt[names[1], 2]:.2f}x on two.")
    ir = cg["gen", "nested", "sine", "nominal"]
    per_sim = ir * 1000
    L += [f"- Throughput: a 1 s run is 1,000 RK4 steps of {ir:,.0f} instructions "
          f"(nested, sine): {per_sim / 1e6:.2f} M instructions; at the measured "
          f"{bt[names[0], 1]:,.0f} sims/s on one thread this core retires "
          f"{per_sim * bt[names[0], 1] / 1e9:.2f} G instructions/s.  7,000 sims/s per thread "
          f"would need {7000 * per_sim / 1e9:.1f} G instructions/s here."]
    if len(names) > 1:
        # the issue's target was set on a machine where the baseline ran ISSUE_BASELINE_RATE
        # sims/s: the same speed-up on this machine is the comparable target
        scaled = ISSUE_TARGET_RATE * bt[names[1], 1] / ISSUE_BASELINE_RATE
        L.append(
            f"- The issue's 7,000 sims/s per thread was set where {names[1]} ran "
            f"{ISSUE_BASELINE_RATE:,} sims/s (issue 12's measurement), i.e. "
            f"{ISSUE_TARGET_RATE / ISSUE_BASELINE_RATE:.2f}x the baseline; here {names[1]} "
            f"runs {bt[names[1], 1]:,.0f} sims/s in the same run, so the same speed-up is "
            f"{scaled:,.0f} sims/s on this machine; measured: {bt[names[0], 1]:,.0f} "
            f"({bt[names[0], 1] / bt[names[1], 1]:.2f}x the baseline: "
            f"{'met' if bt[names[0], 1] >= scaled else 'not met'} as a ratio; the absolute "
            f"7,000 would need {7000 / bt[names[0], 1]:.1f}x the instruction rate this core "
            "retired in the same run).")
    L += [f"- `maglev_sym codegen` into an empty folder, {ctx['codegen_reps']} runs: the best "
          f"{ctx['codegen'][0]:.1f} s wall ({ctx['codegen'][1]:.1f} s CPU: the two plants are "
          f"rendered in two processes), the median {ctx['codegen'][2]:.1f} s wall.", ""]
    return L


def write_report(path: Path, ctx: dict) -> str:
    """Write docs/BENCHMARKS.md from ``ctx``; return its text."""
    L: list[str] = []
    for section in (_head, _callgrind, _budget, _simulator, _checks, _wall, _changes, _misc):
        part = section(ctx)
        while part and part[0] == "":
            part = part[1:]
        if L and L[-1] != "":
            L.append("")  # one blank line between sections
        L += part
    text = "\n".join(L)
    atomic_write_text(path, text)
    return text
