"""``make bench``: the generated simulator against the hand-written loop; writes
docs/BENCHMARKS.md.

Measured: callgrind instructions per RK4 step (generated, every controller and
reference; hand-written, sine) and against ``benchmarks/budget.json``, wall time of the
same runs interleaved in one process (ctypes, one shared library holding both loops), the
fixed cost of ``simulate()``, batch throughput on 1 and 2 threads, the time of
``maglev_sym codegen``, the generated simulator's size and compile time and its
trajectories against a baseline commit's (``benchmarks/compare_builds.py``).  The report
is written by ``benchmarks/report.py``.  ``--quick`` for a short development run.
"""

from __future__ import annotations

import argparse
import ctypes
import json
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
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import compare_builds  # noqa: E402
import simsize  # noqa: E402
from bench_cases import (  # noqa: E402
    CASES,
    DT,
    GEN,
    GLIBC_SINCOS_SHORT,
    MODELS,
    ROOT,
    SIM_BASELINE,
    X0,
)
from harness import (  # noqa: E402
    compile_shared,
    interleaved,
    load_average,
    machine_info,
)
from report import write_report  # noqa: E402

from maglev_sym.runtime.build import LIBRARY_FLAGS, STRICT_FLAGS, find_compiler  # noqa: E402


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


def simulator_build(tmp: Path, baseline: str, reps: int, compare: bool) -> dict:
    """The generated simulator of this tree and of ``baseline``: sizes, -O2 compile time
    (user CPU, the two alternating) and, if ``compare``, the trajectories of
    ``benchmarks/compare_builds.py`` (written to ``compare_builds_issue23.txt``)."""
    gens = {"this tree": GEN}
    base = simsize.generated_at(ROOT, baseline, tmp / "sim-baseline")
    if base is not None:
        gens[baseline] = base
    sizes = {label: {name: simsize.source_stats(g / name) for name in simsize.SIM_SOURCES}
             for label, g in gens.items()}
    load0 = load_average()
    comp = simsize.compile_times(gens, reps=reps)
    load1 = load_average()
    for label, (best, med, _) in comp.items():
        log(f"compile maglev_sim.c ({label}): best {best:.2f} s, median {med:.2f} s user CPU")
    out = HERE / "compare_builds_issue23.txt"
    if compare and base is not None:
        compare_builds.main(["--baseline", baseline, "--out", str(out)])
    flags = " ".join("-c" if f == "-shared" else f for f in LIBRARY_FLAGS)
    cc = subprocess.run([find_compiler(), "--version"], capture_output=True,
                        text=True).stdout.splitlines()[0]
    return {"baseline": baseline, "sizes": sizes, "compile": comp, "reps": reps,
            "load": (load0, load1), "flags": flags, "cc": cc,
            "compare": out.read_text().strip() if out.exists() else "(not run)"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="short development run")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "BENCHMARKS.md")
    ap.add_argument("--baseline", default="ffb329f", help="commit whose batch throughput is "
                    "measured in the same run (the issue's; '' for none)")
    ap.add_argument("--sim-baseline", default=SIM_BASELINE, help="commit whose generated "
                    "simulator's size, compile time and trajectories are compared")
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
        load0 = load_average()
        cg, cg_libm = callgrind_per_step(tmp, steps)
        ctx = {"machine": machine_info(), "load": load0, "cg_steps": steps,
               "cg": cg, "cg_libm": cg_libm, "sincos_share": sincos_long_share(),
               "budget": json.loads((HERE / "budget.json").read_text()),
               "sim": simulator_build(tmp, a.sim_baseline, 1 if q else 3, not q),
               "wall_steps": 10000, "wall": wall_ratio(lib, 10000, 20 if q else 200),
               "fixed": fixed_cost(200 if q else 2000), "batch_n": 400 if q else 4000,
               "batch_reps": 2 if q else 9,
               "batch": batch(libs, 400 if q else 4000, 1.0, 2 if q else 9),
               "scaling_n": 200 if q else 1000, "scaling_reps": 3 if q else 21,
               "scaling": scaling(tmp, 200 if q else 1000, 3 if q else 21),
               "codegen_reps": 1 if q else 3, "codegen": codegen_seconds(1 if q else 3),
               "compare": a.compare.read_text().strip() if a.compare.exists() else "(not run)"}
        ctx["load_end"] = load_average()
    print(write_report(a.out, ctx))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
