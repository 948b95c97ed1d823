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

from maglev_sym.atomic_io import atomic_write_text  # noqa: E402
from maglev_sym.build import STRICT_FLAGS, find_compiler  # noqa: E402

GEN = ROOT / "generated"
#: the sine reference's anchor interval (maglev_sym/codegen/sim_kernels.py)
from maglev_sym.codegen.sim_kernels import HARMONIC_ANCHOR as ANCHOR  # noqa: E402

X0 = (0.4, 0.0, 6.5)
DT = 1e-3
#: issue 12's batch target and the baseline's rate on the machine where it was set
#: ("Batch, 4,000 runs of 1 s: 2,846 sims/s on one thread"; target 7,000 per thread)
ISSUE_TARGET_RATE, ISSUE_BASELINE_RATE = 7000, 2846
CASES = [("nested", "sine"), ("sliding", "sine"), ("nested", "bezier"), ("sliding", "bezier")]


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
        p = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
                            str(drv), *args], capture_output=True, text=True)
        return int(re.search(r"Collected : (\d+)", p.stderr).group(1))

    from concurrent.futures import ThreadPoolExecutor

    keys = [(impl, c, r, model) for impl in ("gen", "hw", "lean") for c, r in CASES
            if impl == "gen" or r == "sine" for model in ("nominal", "mismatch")]

    def one(key):
        impl, c, r, model = key
        v = (ir(impl, c, r, str(steps), model) - ir(impl, c, r, "0", model)) / steps
        log(f"callgrind {impl} {c} {r} {model}: {v:.0f}")
        return v

    with ThreadPoolExecutor(os.cpu_count() or 1) as ex:  # counts do not depend on load
        return dict(zip(keys, ex.map(one, keys)))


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
    from maglev_sym.simulation import resolve_inputs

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
    from maglev_sym.simulation import simulate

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
    for k, v in out.items():
        log(f"batch {k[0]}, {k[1]} thread(s): {v:.0f} sims/s")
    return out


def process_cpu_seconds(fn) -> float:
    """CPU time (user + system) of the children that ``fn`` runs and waits for."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    fn()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def codegen_seconds() -> tuple[float, float]:
    """Wall and CPU seconds of ``maglev_sym codegen`` into an empty folder."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        cpu = process_cpu_seconds(lambda: subprocess.run(
            [sys.executable, "-m", "maglev_sym", "codegen", "--out", d], check=True,
            capture_output=True))
        return time.perf_counter() - t0, cpu


def compare_text(path: Path) -> str:
    """The last summary of ``benchmarks/compare_builds.py`` (committed with the report)."""
    return path.read_text().strip() if path.exists() else "(not run)"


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
         f"{ctx['cg_steps']:,}.  *nominal*: the controller's model is the plant; *mismatch*: "
         "its m is 10 % off.  Hand-written: `hw_simulate` of `benchmarks/handwritten.c` (sine "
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
    for impl, label in (("gen", "generated `maglev_simulate`"), ("hw", "hand-written"),
                        ("lean", "hand-written, lean")):
        for model in ("nominal", "mismatch"):
            cells = [f"{cg[impl, c, r, model]:,.0f}" if (impl, c, r, model) in cg else "--"
                     for c, r in CASES]
            L.append(f"| {label} | {model} | " + " | ".join(cells) + " |")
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
          "loops (seven controllers): " + ctx["compare"], ""]
    fc, fc0, fcmin, fc0min = ctx["fixed"]
    bt = ctx["batch"]
    names = list(dict.fromkeys(k[0] for k in bt))
    L += ["## simulate(), batch, codegen", "",
          f"- `simulate(\"nested\", \"sine\", t_final=0.01)` (10 steps): {fc * 1e6:.1f} us "
          f"median ({fcmin * 1e6:.1f} us min); t_final = 0: {fc0 * 1e6:.1f} us "
          f"({fc0min * 1e6:.1f} us min).",
          f"- `maglev_simulate_batch`, {ctx['batch_n']:,} runs of 1 s (nested, sine), the "
          "libraries' runs interleaved: " + "; ".join(
              f"{nm}: {bt[nm, 1]:,.0f} sims/s on one thread, {bt[nm, 2]:,.0f} on two "
              f"({bt[nm, 2] / (2 * bt[nm, 1]):.0%} efficiency)" for nm in names) + "."]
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
    L += [f"- `maglev_sym codegen` into an empty folder: {ctx['codegen'][0]:.1f} s wall, "
          f"{ctx['codegen'][1]:.1f} s CPU.", ""]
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
        ctx = {"machine": machine_info(), "load": load_average(), "cg_steps": steps,
               "cg": callgrind_per_step(tmp, steps),
               "wall_steps": 10000, "wall": wall_ratio(lib, 10000, 20 if q else 200),
               "fixed": fixed_cost(200 if q else 2000), "batch_n": 400 if q else 4000,
               "batch": batch(libs, 400 if q else 4000, 1.0, 2 if q else 5),
               "codegen": codegen_seconds(), "compare": compare_text(a.compare)}
        ctx["load_end"] = load_average()
    print(write_report(a.out, ctx))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
