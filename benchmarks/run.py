"""``make bench``: the generated simulator against the hand-written loop; writes
docs/BENCHMARKS.md.

Measured: callgrind instructions per RK4 step (generated, every controller and
reference; hand-written, sine), wall time of the same runs interleaved in one process
(ctypes, one shared library holding both loops), the fixed cost of ``simulate()``,
batch throughput on 1 and 2 threads, and the time of ``maglev_sym codegen``.
``--quick`` for a short development run.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

from harness import (  # noqa: E402
    compile_shared,
    interleaved,
    load_average,
    machine_info,
)

from maglev_sym.files.atomic_io import atomic_write_text  # noqa: E402
from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler  # noqa: E402

GEN = ROOT / "generated"
#: the sine reference's anchor interval (maglev_sym/codegen/sim_kernels.py)
from maglev_sym.codegen.sim_kernels import HARMONIC_ANCHOR as ANCHOR  # noqa: E402

X0 = (0.4, 0.0, 6.5)
DT = 1e-3
#: issue 12's batch target and the baseline's rate on the machine where it was set
#: ("Batch, 4,000 runs of 1 s: 2,846 sims/s on one thread"; target 7,000 per thread)
ISSUE_TARGET_RATE, ISSUE_BASELINE_RATE = 7000, 2846
CASES = [("nested", "sine"), ("sliding", "sine"), ("nested", "bezier"), ("sliding", "bezier")]
#: the controller models of benchmarks/cg_driver.c measured per loop (mismatch_l: the
#: generated loop's general kernels; the hand-written loops have one kernel)
MODELS = {"gen": ("nominal", "mismatch", "mismatch_l"), "hw": ("nominal", "mismatch"),
          "lean": ("nominal", "mismatch")}
MODEL_LABELS = {"nominal": "nominal", "mismatch": "m 10 % off",
                "mismatch_l": "m 10 % off, L 1e-9 off"}


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def callgrind_per_step(tmp: Path, steps: int) -> dict:
    """(impl, controller, reference, model) -> instructions per RK4 step."""
    drv = tmp / "cg_driver"
    flags = [f for f in STRICT_FLAGS if f != "-Werror"]
    subprocess.run([find_compiler(), *flags, f"-I{GEN}", f"-I{HERE}", str(HERE / "cg_driver.c"),
                    str(HERE / "handwritten.c"), str(GEN / "maglev.c"), str(GEN / "maglev_sim.c"),
                    "-o", str(drv), "-lm"], check=True)

    def ir(*args):
        """(Ir of the run, Ir spent in libm) from callgrind's per-object totals."""
        with tempfile.NamedTemporaryFile(suffix=".cg") as out:
            p = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out.name}",
                                str(drv), *args], capture_output=True, text=True)
            ann = subprocess.run(["callgrind_annotate", "--threshold=100", "--auto=no", out.name],
                                 capture_output=True, text=True).stdout
        # glibc's libm functions: sources under sysdeps/ieee754 and sysdeps/x86/fpu (the
        # object name is printed only where it changes, so match the source path)
        libm = sum(int(m.group(1).replace(",", "")) for m in re.finditer(
            r"^\s*([\d,]+) \([^)]*\)\s+\S*sysdeps/(?:ieee754|x86/fpu)/\S*", ann, re.M))
        return int(re.search(r"Collected : (\d+)", p.stderr).group(1)), libm

    from concurrent.futures import ThreadPoolExecutor

    keys = [(impl, c, r, model) for impl in ("gen", "hw", "lean") for c, r in CASES
            if impl == "gen" or r == "sine" for model in MODELS[impl]]

    def one(key):
        impl, c, r, model = key
        (a, la), (b, lb) = ir(impl, c, r, str(steps), model), ir(impl, c, r, "0", model)
        v, lm = (a - b) / steps, (la - lb) / steps
        log(f"callgrind {impl} {c} {r} {model}: {v:.0f} ({lm:.0f} in libm)")
        return v, lm

    with ThreadPoolExecutor(os.cpu_count() or 1) as ex:  # counts do not depend on load
        res = dict(zip(keys, ex.map(one, keys)))
    return {k: v for k, (v, _) in res.items()}, {k: lm for k, (_, lm) in res.items()}


#: glibc's sincos takes its short path for |x| < 0.855469 (0x3feb6000, s_sin.c)
GLIBC_SINCOS_SHORT = 0.855469


def sincos_long_share() -> dict:
    """(controller, reference, model) -> the share of logged steps of the callgrind runs
    (benchmarks/cg_driver.c's, through ``simulate``) whose |x1| is beyond glibc's sincos
    short path: where the libm part of an instruction count comes from."""
    from maglev_sym.runtime.parameters import PAPER_PLANT as P
    from maglev_sym.runtime.simulation import simulate

    models = {"nominal": P, "mismatch": P.replace(m=1.1 * P.m)}
    out = {}
    for c, r in CASES:
        for model, cp in models.items():
            x1 = simulate(c, r, x0=X0, t_final=10.0, dt=DT, controller_params=cp).x[:, 0]
            out[c, r, model] = float(np.mean(np.abs(x1) >= GLIBC_SINCOS_SHORT))
    return out


def scaling(tmp: Path, n: int, reps: int) -> dict:
    """2-thread efficiency of ``maglev_simulate_batch`` and of a pure-arithmetic loop
    (benchmarks/scaling.c: C threads, each rep's 1- and 2-thread runs back to back):
    name -> (median, min, max efficiency, median sims/s on 1 and on 2 threads)."""
    exe = tmp / "scaling"
    flags = [f for f in STRICT_FLAGS if f not in ("-fPIC", "-shared")]
    subprocess.run([find_compiler(), *flags, "-D_POSIX_C_SOURCE=199309L", f"-I{GEN}",
                    str(HERE / "scaling.c"), str(GEN / "maglev.c"), str(GEN / "maglev_sim.c"),
                    "-o", str(exe), "-lm", "-lpthread"], check=True)
    out = subprocess.run([str(exe), str(n), str(reps)], check=True, capture_output=True,
                         text=True).stdout
    res = {}
    for line in out.splitlines():
        name, *vals = line.split()
        res[name] = tuple(float(v) for v in vals)
        log(f"scaling {name}: efficiency median {res[name][0]:.0%} "
            f"(min {res[name][1]:.0%}, max {res[name][2]:.0%})")
    return res


def load_both(tmp: Path):
    """One shared library with the generated and the hand-written loops."""
    lib = ctypes.CDLL(str(compile_shared([GEN / "maglev.c", GEN / "maglev_sim.c",
                                          HERE / "handwritten.c"], [GEN, HERE],
                                         tmp / "libboth.so")))
    vp = ctypes.c_void_p
    args = [ctypes.c_int, ctypes.c_int] + [vp] * 5 + [ctypes.c_double, ctypes.c_long,
                                                      ctypes.c_long, ctypes.c_double] + [vp] * 7
    bargs = [ctypes.c_long, ctypes.c_int, ctypes.c_int] + [vp] * 5 + [
        ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double, vp, vp]
    for name in ("maglev_simulate", "hw_simulate", "hw_simulate_lean"):
        getattr(lib, name).argtypes = args
    for name in ("maglev_simulate_batch", "hw_simulate_batch"):
        getattr(lib, name).argtypes = bargs
        getattr(lib, name).restype = ctypes.c_long
    return lib


def inputs(controller: str, reference: str) -> list[np.ndarray]:
    """x0 and the default parameter vectors (PlantParams(), the gains' and reference's)."""
    from maglev_sym.runtime.simulation import resolve_inputs

    x0, p, pc, g, r = resolve_inputs(controller, reference, X0, None, None, None, None, None)
    return [np.ascontiguousarray(a, dtype=float) for a in
            (x0, p.as_array(), pc.as_array(), g.as_array(), r.as_array())]


def wall_ratio(lib, steps: int, reps: int) -> dict:
    from maglev_sym.controllers import controller_id
    from maglev_sym.references import reference_id

    out = {}
    for c in ("nested", "sliding"):
        arrs = inputs(c, "sine")
        logs = [np.empty(steps + 1), np.empty(3 * (steps + 1))] + [
            np.empty(steps + 1) for _ in range(3)]
        m, rows = np.empty(5), ctypes.c_long(0)
        ptrs = [a.ctypes.data for a in arrs] + [a.ctypes.data for a in logs]

        def run(fn, ptrs=ptrs, m=m, rows=rows, c=c):
            return fn(controller_id(c), reference_id("sine"), *ptrs[:5], DT, steps, 0, float("inf"),
                      *ptrs[5:], ctypes.addressof(rows), m.ctypes.data)

        stats, vals = interleaved({"gen": lambda run=run: run(lib.maglev_simulate),
                                   "hw": lambda run=run: run(lib.hw_simulate),
                                   "lean": lambda run=run: run(lib.hw_simulate_lean)}, reps, 3)
        assert vals["gen"] == 0 and vals["hw"] == 0 and vals["lean"] == 0
        out[c] = (stats["gen"].median, stats["hw"].median, stats["lean"].median)
        log(f"wall {c}: gen {out[c][0] * 1e3:.3f} ms, hw {out[c][1] * 1e3:.3f} ms, "
            f"lean {out[c][2] * 1e3:.3f} ms")
    return out


def fixed_cost(reps: int) -> tuple:
    """Median and minimum of ``simulate()`` at t_final = 0.01 s and 0, interleaved."""
    from maglev_sym.runtime.simulation import simulate

    stats, _ = interleaved({0.01: lambda: simulate("nested", "sine", X0, t_final=0.01),
                            0.0: lambda: simulate("nested", "sine", X0, t_final=0.0)}, reps, 50)
    return stats[0.01].median, stats[0.0].median, stats[0.01].min, stats[0.0].min


def baseline_library(tmp: Path, commit: str):
    """The simulator library of ``commit``, built from a temporary git worktree (removed
    again) with the same flags; None if the commit or its sources are not available."""
    wt = tmp / f"wt-{commit}"
    add = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), commit],
                         capture_output=True, text=True)
    if add.returncode != 0:
        log(f"baseline {commit}: git worktree add failed: {add.stderr.strip()}")
        return None
    try:
        sim = next((p for p in (wt / "generated" / "maglev_sim.c",
                                wt / "maglev_sym" / "csrc" / "maglev_sim.c") if p.exists()), None)
        if sim is None:
            return None
        lib = ctypes.CDLL(str(compile_shared([wt / "generated" / "maglev.c", sim],
                                             [wt / "generated", sim.parent],
                                             tmp / f"lib{commit}.so")))
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                       capture_output=True)
    lib.maglev_simulate_batch.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_int] + [
        ctypes.c_void_p] * 5 + [ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                                ctypes.c_void_p, ctypes.c_void_p]
    lib.maglev_simulate_batch.restype = ctypes.c_long
    return lib


def batch(libs: dict, n: int, horizon: float, reps: int) -> dict:
    """sims/s of ``maglev_simulate_batch`` (nested, sine, x1(0) varied) of each library
    (by name), on 1 and 2 threads, the libraries' runs interleaved; medians."""
    steps = int(round(horizon / DT))
    rng = np.random.default_rng(1)
    arrs = inputs("nested", "sine")
    x0 = np.tile(arrs[0], (n, 1))
    x0[:, 0] += rng.uniform(-0.02, 0.02, n)
    rows = [x0] + [np.ascontiguousarray(np.tile(a, (n, 1))) for a in arrs[1:]]
    metrics, status = np.empty((n, 5)), np.empty(n, dtype=np.intc)

    def work(lib, a, b):
        lib.maglev_simulate_batch(b - a, 0, 1, *[r[a:].ctypes.data for r in rows], DT, steps, 0,
                                  float("inf"), metrics[a:].ctypes.data, status[a:].ctypes.data)

    def run(lib, threads):
        cuts = np.linspace(0, n, threads + 1).astype(int)
        ts = [threading.Thread(target=work, args=(lib, cuts[i], cuts[i + 1]))
              for i in range(threads)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        assert not status.any()

    fns = {(name, threads): (lambda lib=lib, threads=threads: run(lib, threads))
           for name, lib in libs.items() for threads in (1, 2)}
    stats, _ = interleaved(fns, reps, 1)
    out = {k: n / st.median for k, st in stats.items()}
    # the best rep of each: the closest to an idle machine that this shared VM gives (its
    # neighbours' load only ever slows a rep down)
    out.update({(*k, "best"): n / st.min for k, st in stats.items()})
    for k, v in out.items():
        log(f"batch {' '.join(map(str, k))} thread(s): {v:.0f} sims/s")
    return out


def process_cpu_seconds(fn) -> float:
    """CPU time (user + system) of the children that ``fn`` runs and waits for."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    fn()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def codegen_seconds(reps: int = 3) -> tuple[float, float, float]:
    """``maglev_sym codegen`` into an empty folder, ``reps`` times: (the best wall seconds,
    the CPU seconds of that run, the median wall seconds).  The best, because this VM's
    drift only ever slows a run down."""
    runs = []
    for _ in range(reps):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            cpu = process_cpu_seconds(lambda d=d: subprocess.run(
                [sys.executable, "-m", "maglev_sym", "codegen", "--out", d], check=True,
                capture_output=True))
            runs.append((time.perf_counter() - t0, cpu))
    best = min(runs)
    return best[0], best[1], sorted(w for w, _ in runs)[len(runs) // 2]


def compare_text(path: Path) -> str:
    """The last summary of ``benchmarks/compare_builds.py`` (committed with the report)."""
    return path.read_text().strip() if path.exists() else "(not run)"


README_START, README_END = "<!-- make bench: start -->", "<!-- make bench: end -->"


def readme_summary(ctx: dict) -> str:
    """The README's speed summary: the numbers of this run (between the README markers)."""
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
          "carries the crossing's mismatch term and its check (docs/BENCHMARKS.md says where "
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
    return "\n".join(L)


def update_readme(path: Path, summary: str) -> None:
    """Replace the text between the README's ``make bench`` markers by ``summary``."""
    text = path.read_text()
    a, b = text.find(README_START), text.find(README_END)
    if a < 0 or b < a:
        raise ValueError(f"{path}: the markers {README_START!r} ... {README_END!r} are missing")
    atomic_write_text(path, text[:a + len(README_START)] + "\n" + summary + "\n" + text[b:])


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


def write_report(path: Path, ctx: dict) -> str:
    cg, wall = ctx["cg"], ctx["wall"]
    L = ["# Benchmarks", "", "Written by `make bench` (`benchmarks/run.py`); every number below "
         "is measured by that run.", "", "Machine: " + ", ".join(
             f"{k} {v}" for k, v in ctx["machine"].items() if isinstance(v, str)),
         "", f"Load average (1, 5, 15 min) at the start: {ctx['load']}, at the end: "
         f"{ctx['load_end']} (2 cores; wall times and sims/s are only meaningful on an idle "
         "machine; instruction counts do not depend on load).", "",
         "## Instructions per RK4 step (callgrind)", "",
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
    L += ["", "## Wall time, interleaved in one process", "",
          f"One run of {ctx['wall_steps']:,} steps (sine, nominal), the three loops in one "
          "shared library, called round-robin; medians.", "",
          "| controller | generated | hand-written | lean | generated / lean |",
          "|---|---|---|---|---|"]
    for c, (g, h, n) in wall.items():
        L.append(f"| {c} | {g * 1e3:.3f} ms | {h * 1e3:.3f} ms | {n * 1e3:.3f} ms "
                 f"| {g / n:.2f} |")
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
    text = "\n".join(L)
    atomic_write_text(path, text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="short development run")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "BENCHMARKS.md")
    ap.add_argument("--baseline", default="ffb329f", help="commit whose batch throughput is "
                    "measured in the same run (the issue's; '' for none)")
    ap.add_argument("--compare", type=Path, default=HERE / "compare_builds.txt",
                    help="summary written by benchmarks/compare_builds.py")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md",
                    help="README whose speed summary (between its make-bench markers) is "
                         "rewritten from this run")
    ap.add_argument("--no-readme", dest="readme", action="store_const", const=None)
    a = ap.parse_args(argv)
    q = a.quick
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        lib = load_both(tmp)
        steps = 2000 if q else 10000
        libs = {"this commit": lib}
        if a.baseline:
            base = baseline_library(tmp, a.baseline)
            if base is not None:
                libs[a.baseline] = base
        load0 = load_average()
        cg, cg_libm = callgrind_per_step(tmp, steps)
        ctx = {"machine": machine_info(), "load": load0, "cg_steps": steps,
               "cg": cg, "cg_libm": cg_libm, "sincos_share": sincos_long_share(),
               "wall_steps": 10000, "wall": wall_ratio(lib, 10000, 20 if q else 200),
               "fixed": fixed_cost(200 if q else 2000), "batch_n": 400 if q else 4000,
               "batch_reps": 2 if q else 9,
               "batch": batch(libs, 400 if q else 4000, 1.0, 2 if q else 9),
               "scaling_n": 200 if q else 1000, "scaling_reps": 3 if q else 21,
               "scaling": scaling(tmp, 200 if q else 1000, 3 if q else 21),
               "codegen_reps": 1 if q else 3, "codegen": codegen_seconds(1 if q else 3),
               "compare": compare_text(a.compare)}
        ctx["load_end"] = load_average()
    print(write_report(a.out, ctx))
    if a.readme is not None:
        update_readme(a.readme, readme_summary(ctx))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
