"""The memory the C calls read and write: NumPy arrays as C arrays, and the simulator's logs.

* :func:`as_c_array`: an input as a C-contiguous array of the declared length (or rows);
* :class:`SimulatorRun`: the logs, metrics, row count and initial state of one simulator
  call in one block, with NumPy views of it, and the pooled call on that block;
* :class:`RunPool`: blocks reused once no view of their previous logs lives;
* :func:`c_addresses`: integer addresses as ``c_void_p`` (passed without conversion).

Which C function is called, with which signature, is :mod:`maglev_sym.runtime.bindings`'
job; this module knows only the layout of the memory.
"""

from __future__ import annotations

import ctypes
import struct
import sys
import threading

import numpy as np

__all__ = ["as_c_array", "SimulatorRun", "RunPool", "c_addresses", "POOL_ROWS", "POOL_DEPTH"]

_METRICS_ROWS = struct.Struct("5dl")  # the five metrics and the row count after the logs


def as_c_array(a, n_cols: int, n_rows: int | None = None, dtype=np.float64) -> np.ndarray:
    """``a`` as a C-contiguous array of ``n_cols`` values, or of shape ``(n_rows, n_cols)``;
    ValueError if it has another size."""
    arr = np.ascontiguousarray(np.asarray(a, dtype=dtype))
    if n_rows is None:
        arr = arr.reshape(-1)
        if arr.size != n_cols:
            raise ValueError(f"expected {n_cols} values, got {arr.size}")
    else:
        arr = arr.reshape(n_rows, -1) if arr.size == n_rows * n_cols else arr
        if arr.shape != (n_rows, n_cols):
            raise ValueError(f"expected shape ({n_rows}, {n_cols}), got {np.shape(a)}")
    return arr


#: runs of at most this many rows get their logs from a ctypes buffer (size a power of two: few
#: cached buffer types; no NumPy address look-ups, which cost microseconds); longer from NumPy
_SMALL_ROWS = 1 << 16


class SimulatorRun:
    """The logs of one simulator call, allocated once, in one block (reused while their
    size fits).  Rows past ``n_rows`` are not written (their values are undefined).

    The block also holds the metrics, the row count and a copy of the initial state
    (``x0``: :meth:`MaglevLibrary.simulate_run` fills it), so that one buffer address
    gives every pointer of the call.  The views (``t``, ``x``...) are made on access.
    """

    def __init__(self, rows: int, nx: int):
        self.rows, self.nx = rows, nx
        self._logs = logs = rows * (4 + nx)
        extra = 5 + 1 + nx  # metrics, n_rows (a C long, 8 bytes or fewer), x0
        if rows <= _SMALL_ROWS:
            self._buf = buf = (ctypes.c_double * (1 << (logs + extra - 1).bit_length()))()
            self._block, base = np.frombuffer(buf), ctypes.addressof(buf)
        else:
            self._buf = self._block = np.empty(logs + extra)
            base = self._block.ctypes.data
        step = rows * 8
        self.pointers = (base, base + 4 * step, base + step, base + 2 * step, base + 3 * step)
        self.tail = (base + 8 * (logs + 5), base + 8 * logs)  # n_rows, metrics
        self.x0_address = base + 8 * (logs + 6)
        self._x_rows = self._block[4 * rows:logs].reshape(rows, nx)  # the x log, row by row
        self._views = self.last_call = None  # see pooled_logs, MaglevLibrary.simulate_logs
        ptrs = c_addresses((self.x0_address, *self.pointers, *self.tail))
        #: x0 pointer, output pointers (c_void_p), the ``struct.Struct`` and offset of the
        #: block's metrics, n_rows and x0
        self.c_args = (ptrs[0], ptrs[1:], struct.Struct(f"6d{nx}d"), 8 * logs)

    def _column(self, i: int, k: int | None = None) -> np.ndarray:
        r = self.rows
        return self._block[i * r:i * r + (r if k is None else k)]

    t = property(lambda self: self._column(0), doc="time of each row, s")
    u = property(lambda self: self._column(1), doc="input at each row, V")
    xref = property(lambda self: self._column(2), doc="reference x1* at each row")
    energy = property(lambda self: self._column(3), doc="cumulative int u^2 dt")

    @property
    def x(self) -> np.ndarray:
        """The state at each row, ``(rows, nx)``."""
        return self._block[4 * self.rows:self._logs].reshape(self.rows, self.nx)

    @property
    def metrics(self) -> np.ndarray:
        """final_error, rms_error, max_abs_u, energy, t_stop (a view)."""
        return self._block[self._logs:self._logs + 5]

    @property
    def x0(self) -> np.ndarray:
        """The initial state passed to the C (a view)."""
        return self._block[self._logs + 6:self._logs + 6 + self.nx]

    @property
    def n_rows(self):
        """The number of rows written (an object with ``.value``, as a ``c_long``)."""
        return ctypes.c_long(self.rows_written())

    def rows_written(self) -> int:
        """The number of rows the simulator wrote."""
        return ctypes.c_long.from_address(self.tail[0]).value

    def logs(self, k: int) -> tuple:
        """Views of the first ``k`` rows: ``(t, x, u, xref, energy)``."""
        r, b = self.rows, self._block
        return (b[:k], self._x_rows[:k], b[r:r + k], b[2 * r:2 * r + k], b[3 * r:3 * r + k])

    def pooled_logs(self, k: int) -> tuple:
        """:meth:`logs`, the last call's view objects again for the same ``k``."""
        v = self._views
        if v is not None and v[0] == k:
            return v[1]
        views = self.logs(k)
        self._views = (k, views)
        return views

    def reference_count(self) -> int:
        """The block's ``sys.getrefcount`` with no view of the logs (:meth:`RunPool.take`)."""
        return sys.getrefcount(self._block)

    def is_free(self) -> bool:
        """No view of the logs lives outside: of the block (a view of a view refers to it)
        nor of :meth:`pooled_logs`' views (``free_refs``: set by :meth:`RunPool.take`)."""
        v = self._views
        if v is None:
            return sys.getrefcount(self._block) == self.free_refs
        rc, vs = sys.getrefcount, v[1]
        return (rc(self._block) == self.free_refs + 5 and rc(vs[0]) == 2 and rc(vs[1]) == 2
                and rc(vs[2]) == 2 and rc(vs[3]) == 2 and rc(vs[4]) == 2)

    def write_x0(self, x0) -> None:
        """Copy the initial state ``x0`` into the block (where ``x0_address`` points)."""
        o = self._logs + 6
        self._buf[o:o + self.nx] = x0

    def pooled_call(self, fn, entry: tuple, addresses: tuple, x0) -> tuple[int, list, tuple]:
        """Call the simulator ``fn`` on this block: ``(status, metrics, logs)``.

        Parameters
        ----------
        fn : ctypes function
            The unprototyped ``<prefix>simulate`` (its arguments are ctypes objects).
        entry : tuple
            ``((controller, reference), (dt, n_steps, hold, u_max))``, the ids as Python
            ints and the scalars as ctypes objects of the declared types.
        addresses : tuple of c_void_p
            The addresses of plant_sim, plant_ctrl, gains and refp.
        x0 : sequence of float
            The initial state, written into the block with the zeroed metrics and row
            count in one write.

        Returns
        -------
        status : int
        metrics : list of float
            final_error, rms_error, max_abs_u, energy, t_stop.
        logs : tuple
            :meth:`pooled_logs` of the rows written.
        """
        x0_ptr, outputs, head, offset = self.c_args
        # metrics, n_rows (0.0 has the bits of a C long 0) and x0, in one write
        head.pack_into(self._buf, offset, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *x0)
        call = self.last_call  # the argument tuple, again for the same entry and addresses
        if call is None or call[0] is not entry or call[1] is not addresses:
            call = self.last_call = (entry, addresses, (*entry[0], x0_ptr, *addresses,
                                                       *entry[1], *outputs))
        status = fn(*call[2])
        *metrics, k = _METRICS_ROWS.unpack_from(self._buf, offset)
        return status, metrics, self.pooled_logs(k)


def c_addresses(addresses) -> tuple:
    """Integer addresses as ``c_void_p`` (ctypes passes them without converting)."""
    return tuple(map(ctypes.c_void_p, addresses))


#: runs of at most this many rows are pooled by :meth:`MaglevLibrary.simulate_logs`
POOL_ROWS = 1 << 12
#: runs kept per size and thread (two are in use when a caller keeps each last result)
POOL_DEPTH = 4


class RunPool:
    """Simulator runs (log blocks) for reuse once every view of their logs is gone.

    A run is free when only it refers to its block: every NumPy view of the logs (and a
    view of a view) refers to the block, so its reference count tells whether a result of
    an earlier call lives.  Runs are per thread; ``busy`` from :meth:`take` until the
    views of the new logs exist (the caller resets it).
    """

    def __init__(self, depth: int = POOL_DEPTH):
        self.depth = depth
        self._local = threading.local()

    def take(self, rows: int, nx: int) -> SimulatorRun:
        """A free run of this thread with at least ``rows`` rows (the next power of two),
        else a new one (kept if fewer than ``depth`` runs of its size are)."""
        size = 1 << (rows - 1).bit_length()
        try:
            runs = self._local.runs
        except AttributeError:
            runs = self._local.runs = {}
        key = (size, nx)
        kept = runs.get(key)
        if kept is None:
            kept = runs[key] = []
        for run in kept:
            if not run.busy and run.is_free():
                run.busy = True
                return run
        run = SimulatorRun(size, nx)
        run.busy, run.free_refs = True, run.reference_count()
        if len(kept) < self.depth:
            kept.append(run)
        return run
