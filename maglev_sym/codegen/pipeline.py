"""The whole generator in one call: every plant rendered (in parallel processes) and
written (derive -> specify -> render -> write; the stages are in :mod:`.functions`,
:mod:`.api`, :mod:`.cmake`)."""

from __future__ import annotations

import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..files.atomic_io import atomic_write_text
from ..plants import get_plant, plants
from .api import render_all, render_plant
from .cmake import render_package

__all__ = ["render_all_parallel", "write_files", "generate"]


def write_files(files: dict[str, str], outdir: str | Path) -> list[Path]:
    """Write rendered files into ``outdir`` (created if needed); return their paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    return [atomic_write_text(out / name, text) for name, text in sorted(files.items())]


def _render_plant_named(name: str) -> dict[str, str]:
    """Worker of :func:`render_all_parallel` (a plant is sent by name)."""
    return render_plant(get_plant(name))


def _default_jobs() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def render_all_parallel(jobs: int | None = None) -> dict[str, str]:
    """``render_all()``, each plant after the first rendered in a worker process.

    Parameters
    ----------
    jobs : int, optional
        Processes in all, this one included (default: the usable CPUs); 1 renders every
        plant here, as :func:`render_all`.

    Returns
    -------
    dict
        ``{file name: text}``, the same as ``render_all()`` returns.

    Raises
    ------
    Exception
        Whatever a worker raised, re-raised here (with the worker's traceback as its
        cause); a worker that dies raises ``BrokenProcessPool``.
    """
    names = list(plants())
    jobs = _default_jobs() if jobs is None else jobs
    if jobs <= 1 or len(names) < 2:
        return render_all()
    # fork where it exists (the imported SymPy and CasADi are inherited; nothing else
    # runs threads here yet), spawn elsewhere
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    if method == "fork":  # sp.simplify imports it at its first call: once, before the fork
        import sympy.physics.units  # noqa: F401
    with ProcessPoolExecutor(max_workers=min(jobs - 1, len(names) - 1),
                             mp_context=multiprocessing.get_context(method)) as pool:
        futures = [pool.submit(_render_plant_named, n) for n in names[1:]]
        parts = [render_plant(get_plant(names[0]))]  # the first plant, in this process
        parts += [f.result() for f in futures]
    files: dict[str, str] = {}
    for part in parts:  # in registry order, as render_all updates them
        files.update(part)
    files.update(render_package())
    return files


def generate(outdir: str | Path = "generated", jobs: int | None = None) -> list[Path]:
    """Run the whole generator into ``outdir`` (``jobs``: see :func:`render_all_parallel`)."""
    return write_files(render_all_parallel(jobs), outdir)
