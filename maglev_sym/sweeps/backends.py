"""Execution backends of a sweep: a local thread/process pool, or dask.distributed.

Both run :func:`.blocks.run_block` on blocks of rows; it is looked up through the
module (``blocks.simulate_block``) at each submit.
"""

from __future__ import annotations

import concurrent.futures as cf
import signal
import socket
import threading

from . import blocks

__all__ = ["LocalBackend", "DaskBackend"]


def _ignore_sigint():  # worker processes: Ctrl-C is handled by the parent only
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _noop():
    return None


class _SigintIgnored:
    """Ignore SIGINT while worker processes start: they inherit SIG_IGN through exec,
    so a Ctrl-C (sent to the whole process group) reaches the parent only."""

    def __enter__(self):
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


class LocalBackend:
    def __init__(self, workers, mode):
        if mode not in ("threads", "processes"):
            raise ValueError(f"local mode must be 'threads' or 'processes', got {mode!r}")
        self.workers, self.mode = workers, mode
        if mode == "threads":  # ctypes releases the GIL: the C runs in parallel
            self.pool = cf.ThreadPoolExecutor(max_workers=workers)
        else:
            import multiprocessing as mp

            with _SigintIgnored():
                self.pool = cf.ProcessPoolExecutor(max_workers=workers,
                                                   mp_context=mp.get_context("spawn"),
                                                   initializer=_ignore_sigint)
                cf.wait([self.pool.submit(_noop) for _ in range(workers)])  # start them all

    def submit(self, i, block):
        return self.pool.submit(blocks.run_block, block)

    def wait(self, pending):
        done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
        return done

    @staticmethod
    def result(fut):
        return fut.result()

    def worker_of(self, fut):
        """Who ran ``fut`` when its failure came from the pool, not from the chunk."""
        return f"local {self.mode} pool on host {socket.gethostname()}"

    def drain(self, pending, grace):
        """Cancel the chunks not started; wait up to ``grace`` s for the running ones."""
        running = [f for f in pending if not f.cancel()]
        try:
            cf.wait(running, timeout=grace)
        except KeyboardInterrupt:  # a second Ctrl-C: do not wait
            pass
        return [f for f in running if f.done() and not f.cancelled()]

    def close(self, interrupted=False):
        """Shut the pool down; interrupted: without waiting, and end the worker processes
        (a worker still in a chunk would otherwise outlive the parent, holding the
        caller's pipes: a reader of the output would hang)."""
        workers = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=not interrupted, cancel_futures=True)
        if interrupted:
            for p in workers:
                p.kill()
            for p in workers:
                p.join(timeout=60)


class DaskBackend:
    def __init__(self, workers, scheduler, client, cluster_kwargs, token):
        try:
            import distributed
        except ImportError as exc:  # pragma: no cover - dask is in the dev extras
            raise ValueError("the dask backend needs dask[distributed]: pip install "
                             "'maglev_sym[dask]'") from exc
        self.distributed, self.token = distributed, token
        self.cluster, self.own_client = None, client is None
        if client is not None:
            self.client = client
        elif scheduler:
            self.client = distributed.Client(scheduler)
        else:
            import logging

            kw = dict(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR)
            kw.update(cluster_kwargs or {})
            with _SigintIgnored():
                self.cluster = distributed.LocalCluster(**kw)
            self.client = distributed.Client(self.cluster)
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.ac = distributed.as_completed()

    def submit(self, i, block):
        f = self.client.submit(blocks.run_block, block, key=f"maglev-sweep-{self.token}-{i}",
                               pure=False)
        self.ac.add(f)
        return f

    def wait(self, pending):
        return {next(self.ac)}

    @staticmethod
    def result(fut):
        return fut.result()

    def worker_of(self, fut):
        """Who ran ``fut`` when its failure came from dask (lost worker...), not the chunk."""
        try:
            where = self.client.who_has([fut]).get(fut.key) or ()
        except Exception:  # noqa: BLE001 - informative only
            where = ()
        sched = getattr(self.client.scheduler, "address", "?")
        return (f"dask worker(s) {', '.join(where)}" if where
                else f"a dask worker of scheduler {sched} (see the error)")

    def drain(self, pending, grace):
        """Keep the chunks already finished, cancel the others (queued or running)."""
        done = [f for f in pending if f.status == "finished"]
        rest = [f for f in pending if f.status != "finished"]
        if rest:
            self.client.cancel(rest)
        return done

    def close(self, interrupted=False):
        if self.own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

