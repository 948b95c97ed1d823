"""Timing, statistics, machine description and C compilation for the benchmarks."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

__all__ = ["Stats", "repeat", "interleaved", "machine_info", "compile_shared", "fmt_time",
           "load_average"]


@dataclass
class Stats:
    """Wall-time samples (s) of one measurement, after the warm-up."""

    samples: list = field(default_factory=list)

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def min(self) -> float:
        return min(self.samples)

    @property
    def max(self) -> float:
        return max(self.samples)

    @property
    def n(self) -> int:
        return len(self.samples)


def repeat(fn, reps: int, warmup: int = 1) -> tuple[Stats, object]:
    """Call ``fn()`` ``warmup`` times untimed, then ``reps`` times timed.

    Returns the Stats and the value of the last call.
    """
    value = None
    for _ in range(warmup):
        value = fn()
    st = Stats()
    for _ in range(reps):
        t0 = time.perf_counter()
        value = fn()
        st.samples.append(time.perf_counter() - t0)
    return st, value


def interleaved(fns: dict, reps: int, warmup: int = 1) -> tuple[dict, dict]:
    """Like :func:`repeat` for several functions, run round-robin (A B C A B C ...).

    Interleaving spreads background load evenly over the compared functions, so
    their ratio is less noisy than if each were repeated in a block.  A function with a
    ``prepare()`` method gets it called, untimed, before each timed call.
    """
    values = {}
    for _ in range(warmup):
        for k, f in fns.items():
            values[k] = f()
    stats = {k: Stats() for k in fns}
    for _ in range(reps):
        for k, f in fns.items():
            if hasattr(f, "prepare"):
                f.prepare()
            t0 = time.perf_counter()
            values[k] = f()
            stats[k].samples.append(time.perf_counter() - t0)
    return stats, values


def fmt_time(s: float) -> str:
    """Seconds with a unit that keeps 3 significant digits."""
    if s != s:
        return "n/a"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if abs(s) >= scale or unit == "ns":
            return f"{s / scale:.3g} {unit}"
    return f"{s:.3g} s"


def load_average() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def _first_line(cmd: list[str]) -> str:
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        text = (out.stdout or out.stderr).strip().splitlines()
        return text[0] if text else "n/a"
    except (OSError, subprocess.SubprocessError):
        return "n/a"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "n/a"


def machine_info() -> dict:
    """CPU, cores, OS, compiler, Python and library versions."""
    import casadi
    import control
    import numpy
    import scipy
    import sympy

    cc = find_compiler()
    libc = " ".join(platform.libc_ver()) or "n/a"
    return {
        "CPU": _cpu_model(),
        "cores (os.cpu_count)": str(os.cpu_count()),
        "OS": platform.platform(),
        "C compiler": f"`{cc}`: {_first_line([cc, '--version'])}",
        "C flags (library and benchmark C)": " ".join(STRICT_FLAGS + ["-fPIC", "-shared"]),
        "libc / libm": libc,
        "valgrind": _first_line(["valgrind", "--version"]),
        "Python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "sympy": sympy.__version__,
        "casadi": casadi.__version__,
        "python-control": control.__version__,
    }


def compile_shared(sources: list[Path], include_dirs: list[Path], out: Path,
                   defines: list[str] | None = None) -> Path:
    """Compile ``sources`` into the shared library ``out`` with the library's own flags."""
    cc = find_compiler()
    cmd = [cc, *STRICT_FLAGS, "-fPIC", "-shared", *[f"-D{d}" for d in (defines or [])],
           *[f"-I{d}" for d in include_dirs], *map(str, sources), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compilation failed:\n{' '.join(cmd)}\n{proc.stderr}")
    return out
