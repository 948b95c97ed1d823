"""Markdown of the sweep throughput benchmark (``docs/SWEEPS.md``), from
:mod:`maglev_sym.analysis.throughput`.
"""

from __future__ import annotations

import numpy as np

from ..analysis.sweeps import T_SINE
from ..analysis.throughput import Throughput

__all__ = ["throughput_markdown"]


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
