"""``make bench``: the generated simulator's size and compile time, against a baseline's.

The baseline's ``generated/`` is read with ``git archive`` (no checkout).  Compile time
is the user CPU time of one ``cc`` run (``RUSAGE_CHILDREN``: cc1 included) compiling
``<stem>_sim.c`` to an object with the library's flags (``maglev_sym.runtime.build.LIBRARY_FLAGS``,
``-c`` for ``-shared``); the two sources' compiles alternate, so that the machine's load
and drift weigh on both alike, and the best and the median of the reps are reported.
"""

from __future__ import annotations

import resource
import statistics
import subprocess
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

from maglev_sym.runtime.build import LIBRARY_FLAGS, find_compiler

__all__ = ["SIM_SOURCES", "source_stats", "generated_at", "compile_user_seconds",
           "compile_times"]

#: the simulator sources measured, by plant
SIM_SOURCES = ("maglev_sim.c", "ball_sim.c")


def source_stats(path: Path) -> tuple[int, int]:
    """(bytes, lines) of a source file."""
    data = path.read_bytes()
    return len(data), data.count(b"\n")


def generated_at(root: Path, commit: str, dest: Path) -> Path | None:
    """``generated/`` of ``commit`` (``git archive``), extracted under ``dest``; None if
    the commit is not available."""
    p = subprocess.run(["git", "-C", str(root), "archive", commit, "generated"],
                       capture_output=True)
    if p.returncode != 0:
        return None
    with tarfile.open(fileobj=BytesIO(p.stdout)) as tar:
        tar.extractall(dest, filter="data")
    return dest / "generated"


def compile_user_seconds(src: Path, include: Path) -> float:
    """User CPU seconds of one compile of ``src`` to an object with the library's flags."""
    flags = ["-c" if f == "-shared" else f for f in LIBRARY_FLAGS]
    with tempfile.TemporaryDirectory() as d:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        subprocess.run([find_compiler(), *flags, f"-I{include}", str(src), "-o",
                        str(Path(d) / "sim.o")], check=True, capture_output=True)
        return resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - r0


def compile_times(gens: dict, name: str = "maglev_sim.c", reps: int = 3) -> dict:
    """``{label: (best, median, all) user CPU seconds}`` of compiling ``name`` of each
    generated folder of ``gens`` (label -> folder), the folders' compiles alternating."""
    runs: dict = {label: [] for label in gens}
    for _ in range(reps):
        for label, g in gens.items():
            runs[label].append(compile_user_seconds(g / name, g))
    return {label: (min(v), statistics.median(v), v) for label, v in runs.items()}
