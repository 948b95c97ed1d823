"""C inputs of a block of rows, and the simulation of one block (what a worker runs)."""

from __future__ import annotations

import os
import socket
import sys
import threading

import numpy as np

from ..controllers import controller_id, controllers
from ..references import REFERENCES, reference_id
from ..runtime.bindings import load_library
from ..runtime.parameters import PAPER_PLANT
from .definition import GAIN_NAMES, NOT_RUN, PLANT_NAMES, REF_NAMES, STATE_NAMES, Sweep

__all__ = ["c_block", "library", "simulate_block", "run_block", "worker_name"]


def c_block(table: dict, lo: int, hi: int, sweep: Sweep) -> dict:
    """The C arrays of rows [lo, hi) (what a worker needs, nothing else)."""
    sl = slice(lo, hi)
    m = hi - lo
    x0 = np.column_stack([table[s][sl] for s in STATE_NAMES])
    plant = PAPER_PLANT.as_array() * (1.0 + np.column_stack(
        [table[f"plant.{p}"][sl] for p in PLANT_NAMES]))
    ctrl = np.array([controller_id(c) for c in table["controller"][sl]], dtype=np.intc)
    refc = np.array([reference_id(r) for r in table["reference"][sl]], dtype=np.intc)
    gains = np.full((m, max(map(len, GAIN_NAMES.values()))), np.nan)
    refp = np.full((m, max(map(len, REF_NAMES.values()))), np.nan)
    for c in sweep.controller:
        rows = ctrl == controller_id(c)
        for j, g in enumerate(GAIN_NAMES[c]):
            gains[rows, j] = table[f"gain.{g}"][sl][rows]
    for r in sweep.reference:
        rows = refc == reference_id(r)
        for j, g in enumerate(REF_NAMES[r]):
            refp[rows, j] = table[f"ref.{g}"][sl][rows]
    hold = np.rint(table["Ts"][sl] / sweep.dt).astype(np.int64)
    u_max = table["u_max"][sl]
    return {"controller": ctrl, "reference": refc, "x0": x0, "plant_sim": plant,
            "plant_ctrl": PAPER_PLANT.as_array(), "gains": gains, "refp": refp, "hold": hold,
            "u_max": u_max, "dt": sweep.dt,  # +inf: no limit (MAGLEV_NO_LIMIT)
            "n_steps": sweep.n_steps, "n_head": sweep.n_head}


_LIB = None


def library():
    global _LIB
    if _LIB is None:
        _LIB = load_library()
    return _LIB


def simulate_block(block: dict) -> tuple[np.ndarray, np.ndarray]:
    """Simulate one block of runs (runs on a worker); return ``(metrics (m, 6), status (m,))``.

    Metrics: final |e|, RMS e, max |u|, int u^2, t_stop, tail RMS e (nan without a
    tail).  Rows are grouped by the per-call arguments (controller, reference, hold,
    u_max) and each group is one ``maglev_simulate_batch`` call (two with a tail);
    every row is simulated independently, so a row's result depends on that row only.
    """
    lib = library()
    m = len(block["controller"])
    metrics, status = np.full((m, 6), np.nan), np.full(m, NOT_RUN, dtype=np.intc)
    keys = np.column_stack([block["controller"], block["reference"], block["hold"],
                            block["u_max"]]).astype(float)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    for gi, (c, r, hold, u_max) in enumerate(uniq):
        rows = np.flatnonzero(inv == gi)
        c, r = int(c), int(r)
        ng = len(GAIN_NAMES[list(controllers())[c]])
        nr = len(REF_NAMES[list(REFERENCES)[r]])
        k = len(rows)
        x0 = np.ascontiguousarray(block["x0"][rows])
        ps = np.ascontiguousarray(block["plant_sim"][rows])
        pc = np.ascontiguousarray(np.broadcast_to(block["plant_ctrl"], (k, len(PLANT_NAMES))))
        g = np.ascontiguousarray(block["gains"][rows, :ng])
        rp = np.ascontiguousarray(block["refp"][rows, :nr])
        arrays = (x0, ps, pc, g, rp)
        n_full = int(block["n_steps"])
        out, st = lib.simulate_batch(c, r, *arrays, block["dt"], n_full, hold, u_max)
        metrics[rows, :5], status[rows] = out, st
        n_head = block.get("n_head")
        if n_head is not None:  # RMS over the tail from the run and its exact prefix
            head, _ = lib.simulate_batch(c, r, *arrays, block["dt"], n_head, hold, u_max)
            s_full = out[:, 1] ** 2 * (n_full + 1)
            s_head = head[:, 1] ** 2 * (n_head + 1)
            tail = np.sqrt(np.maximum(0.0, (s_full - s_head) / (n_full - n_head)))
            metrics[rows, 5] = np.where(st == 0, tail, np.nan)
    return metrics, status



def worker_name() -> str:
    """Who runs this code: the dask worker's address and host, or host, pid and thread."""
    host = socket.gethostname()
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            w = get_worker()
            return f"dask worker {w.name} at {w.address} (host {host}, pid {os.getpid()})"
        except (ValueError, ImportError, AttributeError):
            pass  # not inside a dask task
    return f"host {host}, pid {os.getpid()}, thread {threading.current_thread().name}"


def run_block(block: dict) -> dict:
    """What a worker runs: :func:`simulate_block`, with a failure returned, not raised.

    Returns ``{"metrics", "status"}`` or, if the block failed (e.g. this worker cannot
    build or load the C library), ``{"error": "Type: message", "worker": worker_name()}``
    -- recorded by the driver in the sweep's metadata; the block's rows stay not run.
    ``simulate_block`` is the module global at the time of the call (tests replace it).
    """
    try:
        metrics, status = simulate_block(block)
    except Exception as exc:  # noqa: BLE001 - any failure of a chunk is data for the driver
        return {"error": f"{type(exc).__name__}: {exc}", "worker": worker_name()}
    return {"metrics": metrics, "status": status}
