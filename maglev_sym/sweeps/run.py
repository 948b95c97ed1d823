"""run_sweep: expand, cut into chunks, simulate on a backend, collect a :class:`SweepResult`."""

from __future__ import annotations

import json
import math
import os
import sys
import time
import zlib

import numpy as np

from ..files.signals import signal_name, signal_of
from .backends import DaskBackend, LocalBackend
from .blocks import c_block, library
from .definition import CHUNK_STEPS, METRICS, NOT_RUN, Sweep
from .expand import expand
from .results import SweepResult, outcome_of, reason_name
from .resume import check_previous, previous_results

__all__ = ["run_sweep"]


def run_sweep(sweep: Sweep, backend: str = "local", workers: int | None = None,
              mode: str = "threads", scheduler: str | None = None, client=None,
              chunk_size: int | None = None, progress: bool = True, on_chunk=None,
              cluster_kwargs: dict | None = None, grace: float = 5.0,
              previous: dict | None = None) -> SweepResult:
    """Expand ``sweep``, simulate every run on a backend, return the :class:`SweepResult`.

    Parameters
    ----------
    sweep : Sweep or dict
    backend : {"local", "dask"}
        ``local``: a thread pool (``mode="threads"``, the C releases the GIL) or a
        process pool (``mode="processes"``) of ``workers`` (default: all cores).
        ``dask``: dask.distributed: ``client`` or ``scheduler`` (address of an existing
        cluster; its workers need maglev_sym and a C compiler) or, by default, a
        LocalCluster of ``workers`` single-threaded processes (``cluster_kwargs``
        overrides its arguments, e.g. ``{"processes": False}``).
    chunk_size : int, optional
        Runs per task (default: about 16 tasks per worker, each at most ~2e6 RK4
        steps, i.e. about a second).  Does not change the results.
    progress : bool
        tqdm progress bar on stderr.
    on_chunk : callable, optional
        ``on_chunk(n_done, n_runs)`` after each finished chunk (main thread).
    cluster_kwargs : dict, optional
        Arguments of the LocalCluster (dask backend without ``client``/``scheduler``).
    grace : float
        After Ctrl-C or SIGTERM, seconds to wait for the chunks already running (local
        backend).
    previous : dict, optional
        Resume: the run table of an earlier, incomplete run of this same sweep (e.g.
        ``read_table`` of its output).  Its inputs must equal this sweep's expansion
        row by row; its finished rows are kept as they are and only its ``not_run``
        rows are simulated (the result equals an uninterrupted run's, bit for bit).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        A bad definition, or a ``previous`` table of another sweep (before any work).

    Notes
    -----
    A chunk that fails (an exception on its worker, a lost worker) does not stop the
    sweep: its rows stay ``not_run`` and ``result.failures`` records the chunk, its
    runs, the worker and the error; the other chunks run to the end.

    Ctrl-C (KeyboardInterrupt), or SIGTERM where it raises
    :class:`~maglev_sym.files.signals.Terminated` (the CLI), stops the sweep cleanly:
    queued chunks are cancelled, running ones get ``grace`` seconds to finish (a second
    signal skips the wait), worker processes are ended, finished results are kept, the
    rest get ``status = -1`` (``not_run``), ``result.interrupted`` is True and
    ``result.stop_signal`` names the signal.
    """
    if isinstance(sweep, dict):
        sweep = Sweep.from_dict(sweep)
    _check_options(backend, workers, chunk_size)
    table = expand(sweep)  # all validation happens here, before any work
    n = len(table["run"])
    metrics = np.full((n, 6), np.nan)
    status = np.full(n, NOT_RUN, dtype=np.int64)
    if previous is not None:  # resume: keep the runs already run
        check_previous(previous, table, sweep)
        kept = previous_results(previous, sweep)
        metrics[:], status[:] = kept
    todo = np.flatnonzero(status == NOT_RUN)
    n_kept = n - len(todo)
    library()  # build the library once, before workers look for it
    ex, bounds, info = _backend(sweep, todo, backend, workers, mode, scheduler, client,
                                cluster_kwargs, chunk_size)
    workers = ex.workers
    from tqdm import tqdm

    bar = tqdm(total=n, initial=n_kept, unit="run", disable=not progress, file=sys.stderr,
               smoothing=0.05, desc=f"sweep ({backend}, {workers} worker{'s' * (workers > 1)})")
    chunks = _Chunks(ex, bounds, metrics, status, bar)
    elapsed, interrupted = chunks.run(table, sweep, n_kept, on_chunk, grace)
    table = _with_results(table, sweep, status, metrics)
    return SweepResult(sweep, table, interrupted, elapsed, info, chunks.failures, n_kept,
                       chunks.stop_signal)


def _check_options(backend: str, workers, chunk_size) -> None:
    if backend not in ("local", "dask"):
        raise ValueError(f"backend must be 'local' or 'dask', got {backend!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if chunk_size is not None and not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise ValueError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")


def _backend(sweep: Sweep, todo: np.ndarray, backend: str, workers, mode, scheduler, client,
             cluster_kwargs, chunk_size) -> tuple:
    """``(executor, chunk bounds, info)``: the backend started, the rows to run cut into
    chunks, and the description of both in the result."""
    workers = workers or os.cpu_count() or 1
    token = f"{zlib.crc32(json.dumps(sweep.to_dict(), sort_keys=True).encode()):08x}-{os.getpid()}" \
            f"-{time.monotonic_ns()}"
    ex = (LocalBackend(workers, mode) if backend == "local"
          else DaskBackend(workers, scheduler, client, cluster_kwargs, token))
    workers = ex.workers
    if chunk_size is None:  # ~16 tasks per worker, each at most ~1 s (2e6 RK4 steps)
        chunk_size = max(1, min(math.ceil(len(todo) / (16 * workers)),
                                int(CHUNK_STEPS // max(1, sweep.n_steps))))
    bounds = chunk_bounds(todo, chunk_size)
    info = {"name": backend, "workers": workers, "chunk_size": chunk_size, "chunks": len(bounds)}
    if backend == "local":
        info["mode"] = mode
    else:
        info["scheduler"] = scheduler or ("client" if client is not None else "LocalCluster")
    return ex, bounds, info


class _Chunks:
    """The chunks of one sweep on a backend: submitted (at most 4 per worker in flight),
    collected into ``metrics`` and ``status`` (or recorded in ``failures``), drained on
    Ctrl-C or when the backend itself fails."""

    def __init__(self, ex, bounds, metrics: np.ndarray, status: np.ndarray, bar):
        self.ex, self.bounds, self.bar = ex, bounds, bar
        self.metrics, self.status = metrics, status
        self.pending: dict = {}
        self.failures: list = []
        self.stop_signal: int | None = None

    def collect(self, f) -> int:
        """Store a finished chunk's results, or record its failure; return its size."""
        i = self.pending.pop(f)
        lo, hi = self.bounds[i]
        try:
            out = self.ex.result(f)
        except Exception as exc:  # noqa: BLE001 - lost worker, cancelled task, ...
            out = {"error": f"{type(exc).__name__}: {exc}", "worker": self.ex.worker_of(f)}
        if "error" in out:
            self.failures.append({"chunk": i, "first_run": int(lo), "last_run": int(hi - 1),
                                  "n_runs": int(hi - lo), "worker": out["worker"],
                                  "error": out["error"]})
        else:
            self.metrics[lo:hi], self.status[lo:hi] = out["metrics"], out["status"]
        self.bar.update(hi - lo)
        return hi - lo

    def run(self, table: dict, sweep: Sweep, n_kept: int, on_chunk, grace: float
            ) -> tuple[float, bool]:
        """Run every chunk; return ``(elapsed seconds, interrupted)``."""
        ex, bounds, pending, status = self.ex, self.bounds, self.pending, self.status
        n = len(status)
        interrupted = False
        t0 = time.perf_counter()
        nxt, n_done = 0, n_kept
        try:
            max_in_flight = 4 * ex.workers
            while nxt < len(bounds) or pending:
                while nxt < len(bounds) and len(pending) < max_in_flight:
                    lo, hi = bounds[nxt]
                    pending[ex.submit(nxt, c_block(table, lo, hi, sweep))] = nxt
                    nxt += 1
                for f in ex.wait(set(pending)):
                    n_done += self.collect(f)
                    if on_chunk is not None:
                        on_chunk(n_done, n)
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (files.signals.Terminated)
            interrupted, self.stop_signal = True, signal_of(exc)
            for f in ex.drain(list(pending), grace):  # keep whatever finishes meanwhile
                self.collect(f)
            n_run = int(np.count_nonzero(status != NOT_RUN))
            self.bar.write(f"interrupted ({signal_name(self.stop_signal)}): {n_run} of {n} "
                           "runs finished; the rest are marked not_run")
        except Exception as exc:  # noqa: BLE001 - the backend itself failed: keep what finished
            lost = {"chunk": None, "first_run": None, "last_run": None, "n_runs": None,
                    "worker": "backend", "error": f"{type(exc).__name__}: {exc}"}
            for f in ex.drain(list(pending), grace):
                self.collect(f)
            lost["n_runs"] = int(np.count_nonzero(status == NOT_RUN)) - sum(
                x["n_runs"] for x in self.failures)
            self.failures.append(lost)
        finally:
            elapsed = time.perf_counter() - t0
            self.bar.close()
            ex.close(interrupted or bool(self.failures))
        return elapsed, interrupted


def _with_results(table: dict, sweep: Sweep, status: np.ndarray, metrics: np.ndarray) -> dict:
    """The run table with the status, stop reason, outcome and metrics of every run."""
    n = len(status)
    table = dict(table)
    table["status"] = status
    table["stop_reason"] = np.array([reason_name(s) for s in status.tolist()], dtype=str).reshape(n)
    table["outcome"] = outcome_of(status, metrics[:, 0 if sweep.tail is None else 5],
                                  sweep.tol).reshape(n)
    # a run stopped at its very first evaluation has no evaluated step: its errors and
    # peak voltage are undefined (nan, as in simulate().metrics), not 0
    empty = (status > 0) & (metrics[:, 4] == 0.0)
    metrics[empty, 0:3] = np.nan
    for j, name in enumerate(METRICS):
        table[name] = metrics[:, j]
    if sweep.tail is not None:
        table["tail_rms_error"] = metrics[:, 5]
    return table


def chunk_bounds(rows: np.ndarray, chunk_size: int) -> list[tuple[int, int]]:
    """``[lo, hi)`` ranges covering the sorted row indices ``rows``, each contiguous and
    at most ``chunk_size`` long (all rows when nothing was run before)."""
    if len(rows) == 0:
        return []
    breaks = np.flatnonzero(np.diff(rows) != 1) + 1
    out = []
    for seg in np.split(rows, breaks):
        a, b = int(seg[0]), int(seg[-1]) + 1
        out += [(lo, min(b, lo + chunk_size)) for lo in range(a, b, chunk_size)]
    return out
