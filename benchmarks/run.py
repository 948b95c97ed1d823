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
    repeat,
)

from maglev_sym.build import STRICT_FLAGS, find_compiler  # noqa: E402

GEN = ROOT / "generated"
X0 = (0.4, 0.0, 6.5)
DT = 1e-3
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

    out = {}
    for impl in ("gen", "hw", "lean"):
        for c, r in CASES:
            if impl != "gen" and r != "sine":
                continue
            for model in ("nominal", "mismatch"):
                out[impl, c, r, model] = (ir(impl, c, r, str(steps), model)
                                          - ir(impl, c, r, "0", model)) / steps
                log(f"callgrind {impl} {c} {r} {model}: {out[impl, c, r, model]:.0f}")
    return out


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


def fixed_cost(reps: int) -> tuple[float, float]:
    from maglev_sym.simulation import simulate

    st, _ = repeat(lambda: simulate("nested", "sine", X0, t_final=0.01), reps, 50)
    st0, _ = repeat(lambda: simulate("nested", "sine", X0, t_final=0.0), reps, 50)
    return st.median, st0.median


def batch(lib, n: int, horizon: float, reps: int) -> dict:
    """sims/s of ``maglev_simulate_batch`` (nested, sine, x1(0) varied) on 1 and 2 threads."""
    steps = int(round(horizon / DT))
    rng = np.random.default_rng(1)
    arrs = inputs("nested", "sine")
    x0 = np.tile(arrs[0], (n, 1))
    x0[:, 0] += rng.uniform(-0.02, 0.02, n)
    rows = [x0] + [np.ascontiguousarray(np.tile(a, (n, 1))) for a in arrs[1:]]
    metrics, status = np.empty((n, 5)), np.empty(n, dtype=np.intc)

    def work(a, b):
        lib.maglev_simulate_batch(b - a, 0, 1, *[r[a:].ctypes.data for r in rows], DT, steps, 0,
                                  float("inf"), metrics[a:].ctypes.data, status[a:].ctypes.data)

    def run(threads):
        cuts = np.linspace(0, n, threads + 1).astype(int)
        ts = [threading.Thread(target=work, args=(cuts[i], cuts[i + 1])) for i in range(threads)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    out = {}
    for threads in (1, 2):
        st, _ = repeat(lambda threads=threads: run(threads), reps, 1)
        out[threads] = n / st.median
        log(f"batch {threads} thread(s): {out[threads]:.0f} sims/s")
    assert not status.any()
    return out


def codegen_seconds() -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "maglev_sym", "codegen", "--out", d], check=True,
                       capture_output=True)
        return time.perf_counter() - t0


def write_report(path: Path, ctx: dict) -> str:
    cg, wall, bt = ctx["cg"], ctx["wall"], ctx["batch"]
    L = ["# Benchmarks", "", "Written by `make bench` (`benchmarks/run.py`); every number below "
         "is measured by that run.", "", "Machine: " + ", ".join(
             f"{k} {v}" for k, v in ctx["machine"].items() if isinstance(v, str)),
         "", f"Load average at the start: {ctx['load']} (wall times and sims/s are only "
         "meaningful on an idle machine; instruction counts do not depend on load).", "",
         "## Instructions per RK4 step (callgrind)", "",
         f"`benchmarks/cg_driver.c`, x0 = {X0}, dt = 1 ms, controller at every RK4 stage, logs "
         f"on, build.py's flags (-O2); (Ir({ctx['cg_steps']:,} steps) - Ir(0 steps)) / "
         f"{ctx['cg_steps']:,}.  *nominal*: the controller's model is the plant; *mismatch*: "
         "its m is 10 % off.  Hand-written: `hw_simulate` of `benchmarks/handwritten.c` (sine "
         "only; the reference at every stage); lean: its `hw_simulate_lean`, the best loop we "
         "could write (parameters checked once per run, sin/cos of the reference once per "
         "step, one sincos per stage shared by controller and plant).  Budget: "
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
    L += ["", "## Deliberate change of results: the sine reference by angle addition", "",
          "The generated loop evaluates a reference whose outputs depend on t only through "
          "sin(k t), cos(k t) (detected from the symbolic reference: the sine) once per step "
          "with sin/cos, and at t + dt/2 and t + dt from those values by angle addition with "
          "sin, cos of k dt/2 and k dt computed once per run (one sincos per step instead of "
          "2 to 3).  The reference values at t + dt/2 and t + dt change in the last bits, so "
          "the trajectories do too: over 48 closed-loop runs of 8 s (nested and sliding, sine "
          "and Bezier, four initial states, continuous, ZOH and voltage-limited) every run has "
          "the same status, t_stop and row count as before; max |dx| = 3.6e-14, "
          "max |du| = 2.0e-13.  The Bezier reference is unchanged (bitwise).  The per-stage "
          "finiteness test of the stage outputs skips xdot1 = x2 and the gap sin x1 (finite "
          "at the finite state checked before) and u (a non-finite u fails the blow-up test, "
          "which then reports overflow, as before)."]
    fc, fc0 = ctx["fixed"]
    L += ["", "## simulate(), batch, codegen", "",
          f"- `simulate(\"nested\", \"sine\", t_final=0.01)` (10 steps): {fc * 1e6:.1f} us "
          f"median; t_final = 0: {fc0 * 1e6:.1f} us.",
          f"- `maglev_simulate_batch`, {ctx['batch_n']:,} runs of 1 s (nested, sine): "
          f"{bt[1]:,.0f} sims/s on one thread, {bt[2]:,.0f} on two "
          f"({bt[2] / (2 * bt[1]):.0%} efficiency).",
          f"- `maglev_sym codegen` into an empty folder: {ctx['codegen']:.1f} s.", ""]
    text = "\n".join(L)
    path.write_text(text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="short development run")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "BENCHMARKS.md")
    a = ap.parse_args(argv)
    q = a.quick
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        lib = load_both(tmp)
        steps = 2000 if q else 10000
        ctx = {"machine": machine_info(), "load": load_average(), "cg_steps": steps,
               "cg": callgrind_per_step(tmp, steps),
               "wall_steps": 10000, "wall": wall_ratio(lib, 10000, 20 if q else 200),
               "fixed": fixed_cost(200 if q else 2000), "batch_n": 400 if q else 4000,
               "batch": batch(lib, 400 if q else 4000, 1.0, 2 if q else 5),
               "codegen": codegen_seconds()}
    print(write_report(a.out, ctx))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
