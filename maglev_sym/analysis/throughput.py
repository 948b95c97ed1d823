"""Throughput: the same sweep on every backend (local threads and processes, Dask),
interleaved repeats, runs per second and per CPU-second, and the machine's load.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass

import numpy as np

from ..files.signals import interruption
from ..sweeps import Sweep, grid, run_sweep
from .sweeps import PAPER_CONTROLLERS, T_SINE, SweepRunner

__all__ = ["Throughput", "throughput"]


@dataclass
class Throughput:
    """Runs per second of each backend (interleaved repeats), and the machine's load."""

    n: int
    repeats: int
    steps: int
    cases: list  # (name, run_sweep keyword arguments)
    rates: dict  # name -> [runs/s per repeat]
    cpu_rate: dict  # name -> [runs per CPU-second] (thread backends)
    overhead: dict  # name -> [wall - simulation time, s]
    load_before: float
    load_after: float
    cores: int
    machine: str


def throughput(runner: SweepRunner) -> Throughput:
    """The same sweep on every backend; raises AssertionError if any table differs."""
    n, reps = runner.p["bench"], runner.p["repeats"]
    sw = Sweep(controller=PAPER_CONTROLLERS[0], reference="sine", t_final=T_SINE,
               axes={"x1_0": grid(0.3, 0.5, n), "x3_0": "equilibrium"})
    cases = [("local, threads, 1 worker", dict(backend="local", workers=1)),
             ("local, threads, 2 workers", dict(backend="local", workers=2)),
             ("local, processes, 2 workers", dict(backend="local", workers=2,
                                                 mode="processes")),
             ("dask, LocalCluster, 2 workers (processes)", dict(backend="dask", workers=2))]
    load0 = os.getloadavg()[0]
    rates = {name: [] for name, _ in cases}
    cpu_rate = {name: [] for name, _ in cases}
    over = {name: [] for name, _ in cases}
    ref = None
    for _ in range(reps):  # interleaved, so that a change of machine load hits every case
        for name, kw in cases:
            t0, c0 = time.perf_counter(), time.process_time()
            r = run_sweep(sw, progress=False, **kw)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if r.interrupted:  # Ctrl-C or SIGTERM: the caller's clean stop
                raise interruption(r.stop_signal)
            rates[name].append(r.runs_per_second)
            over[name].append(wall - r.elapsed)
            if kw.get("mode", "threads") == "threads" and kw["backend"] == "local":
                cpu_rate[name].append(len(r) / cpu)
            if ref is None:
                ref = r.table
            if not all(np.array_equal(ref[k], r.table[k], equal_nan=ref[k].dtype.kind == "f")
                       for k in ref):
                raise AssertionError(f"{name}: table differs from the first backend")
    load1 = os.getloadavg()[0]
    return Throughput(n, reps, sw.n_steps, cases, rates, cpu_rate, over, load0, load1,
                      os.cpu_count(), platform.machine())
