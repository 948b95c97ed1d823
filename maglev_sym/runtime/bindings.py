"""ctypes bindings to the compiled library, driven by ``generated/manifest.json``.

Signatures are declared once, at load.  Every call checks the C status and
turns a nonzero one into :class:`MaglevStatusError` (a ``ValueError``) that names
the function, the status and, for batch calls, the first failing point.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import struct
import sys
import threading
from functools import cache
from pathlib import Path

import numpy as np

from ..plants import default_plant, get_plant
from .arguments import real
from .build import build_library, default_generated_dir
from .c_arrays import SIM_ARRAYS, as_c_array, step_count

__all__ = ["MaglevStatusError", "MaglevLibrary", "load_library", "manifest_path",
           "SimulatorRun", "RunPool", "c_addresses", "host_libm_sincos"]

_dptr = ctypes.POINTER(ctypes.c_double)
_iptr = ctypes.POINTER(ctypes.c_int)
_vp = ctypes.c_void_p
_METRICS_ROWS = struct.Struct("5dl")  # the five metrics and the row count after the logs
_SCALARS = (ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double)  # dt n hold u_max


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


_POOL = RunPool()


class MaglevStatusError(ValueError):
    """A generated C function returned a nonzero status."""

    def __init__(self, function: str, status: int, meaning: str, index: int | None = None):
        self.function, self.status, self.index = function, status, index
        where = "" if index is None else f" at point {index}"
        super().__init__(f"{function}{where} returned status {status}: {meaning}")


def _p(arr: np.ndarray):
    return arr.ctypes.data_as(_dptr)


class MaglevLibrary:
    """The loaded shared library and its manifest.

    Parameters
    ----------
    path : Path
        Shared library to load.
    manifest : dict
        Parsed ``generated/manifest.json``.
    """

    def __init__(self, path: Path, manifest: dict, precision: str = "double"):
        self.path = Path(path)
        self.manifest = manifest
        self.precision = precision
        self.dtype = np.float64 if precision == "double" else np.float32
        ctype = ctypes.c_double if precision == "double" else ctypes.c_float
        self._ptr = ctypes.POINTER(ctype)
        prefix = manifest["prefix"] if precision == "double" else manifest["float_prefix"]
        self._lib = ctypes.CDLL(str(path))
        self.functions = {}
        for f in manifest["functions"]:
            short = f["name"][len(manifest["prefix"]):]
            self.functions[short] = dict(f, name=prefix + short)
        self.status_meaning = {v["value"]: f"{k}: {v['meaning']}"
                               for k, v in manifest["status_codes"].items()}
        self.status_name = {v["value"]: k for k, v in manifest["status_codes"].items()}
        for f in self.functions.values():
            nin = len(f["inputs"])
            fn = getattr(self._lib, f["name"])
            fn.argtypes = [self._ptr] * (nin + 1)
            fn.restype = ctypes.c_int
            bfn = getattr(self._lib, f["name"] + "_batch")
            bfn.argtypes = [ctypes.c_long] + [self._ptr] * (nin + 1) + [_iptr]
            bfn.restype = ctypes.c_long
        self.raw = self._lib
        self.nx = manifest["vectors"]["x"]["length"]
        self.controller_ids = {c["name"]: c["id"] for c in manifest["controllers"]}
        self.reference_ids = {r["name"]: r["id"] for r in manifest["references"]}
        self._sim = self._simb = self._sim_raw = None
        #: (controller, reference, dt, n_steps, hold, u_max) -> their ctypes objects
        self._heads: dict = {}
        if precision == "float":
            return
        sim = getattr(self._lib, manifest["prefix"] + "simulate")
        # addresses as plain integers (c_void_p): data_as() costs microseconds per array
        vp = ctypes.c_void_p
        sim.argtypes = [ctypes.c_int, ctypes.c_int] + [vp] * 5 + [
            ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double] + [vp] * 7
        sim.restype = ctypes.c_int
        # unprototyped (restype int), for simulate_logs: ctypes objects of the declared types
        self._sim_raw = self._lib[manifest["prefix"] + "simulate"]
        simb = getattr(self._lib, manifest["prefix"] + "simulate_batch")
        simb.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_int] + [_dptr] * 5 + [
            ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double, _dptr, _iptr]
        simb.restype = ctypes.c_long
        self._sim, self._simb = sim, simb

    def simulate(self, controller: int, reference: int, x0, plant_sim, plant_ctrl, gains, refp,
                 dt: float, n_steps: int, hold: int, u_max: float,
                 run: SimulatorRun | None = None) -> tuple[int, SimulatorRun]:
        """Call ``<prefix>simulate``; return ``(status, run)`` (logs in ``run``, rows ``run.n_rows``).

        Arrays must be contiguous float64 of the right lengths (see
        :meth:`maglev_sym.runtime.simulation.simulate`, which checks every argument first); they
        are converted with ``np.ascontiguousarray`` (no copy if they already are).
        """
        if self._sim is None:
            raise ValueError("only the double-precision library contains the simulator")
        dt, n_steps, hold, u_max = self._sim_scalars(controller, reference, dt, n_steps, hold,
                                                     u_max)
        rows = n_steps + 1
        if run is None or run.rows < rows or run.x.shape[1] != self.nx:
            run = SimulatorRun(rows, self.nx)
        arrays = [np.ascontiguousarray(a, dtype=np.float64)
                  for a in (x0, plant_sim, plant_ctrl, gains, refp)]
        for a, n, nm in zip(arrays, self._sim_lengths(controller, reference), SIM_ARRAYS):
            if a.size != n:
                raise ValueError(f"simulate: {nm} must have {n} values, got {a.size}")
        return self.simulate_addresses(controller, reference,
                                       [a.ctypes.data for a in arrays], dt, n_steps, hold,
                                       u_max, run)

    def _sim_scalars(self, controller, reference, dt, n_steps, hold, u_max) -> tuple:
        """The checked scalar arguments of the simulator: ``(dt, n_steps, hold, u_max)``."""
        for value, ids, nm in ((controller, self.controller_ids, "controller"),
                               (reference, self.reference_ids, "reference")):
            if isinstance(value, bool) or value not in ids.values():
                raise ValueError(f"simulate: {nm} must be a C id {ids}, got {value!r}")
        dt = real(dt, "dt", minimum=0.0, unit="s")
        u_max = math.inf if u_max is None else float(u_max)
        if not u_max > 0:  # NaN, 0 and negative are refused by the C too (status 2)
            raise ValueError(f"simulate: u_max must be > 0 (inf or None: no limit), got {u_max!r}")
        return dt, step_count(n_steps, "n_steps"), step_count(hold, "hold"), u_max

    def _sim_lengths(self, controller: int, reference: int) -> tuple:
        v = self.manifest["vectors"]
        ctrl = {c["id"]: c["gains"] for c in self.manifest["controllers"]}
        ref = {r["id"]: r["name"] for r in self.manifest["references"]}
        n = {k: v[k]["length"] for k in v}
        return (self.nx, n["plant"], n["plant"], n.get(ctrl.get(controller), 0),
                n.get(ref.get(reference), 0))

    def simulate_addresses(self, controller: int, reference: int, addresses, dt: float,
                           n_steps: int, hold: int, u_max: float,
                           run: SimulatorRun | None = None) -> tuple[int, SimulatorRun]:
        """:meth:`simulate` on the addresses of the five input arrays (x0, plant_sim,
        plant_ctrl, gains, refp): the caller keeps them alive and of the right lengths."""
        rows = n_steps + 1
        if run is None or run.rows < rows or run.x.shape[1] != self.nx:
            run = SimulatorRun(rows, self.nx)
        status = self._sim(controller, reference, *addresses, dt, n_steps, hold, u_max,
                           *run.pointers, *run.tail)
        return status, run

    def simulate_run(self, controller: int, reference: int, x0, addresses, dt: float,
                     n_steps: int, hold: int, u_max: float) -> tuple[int, SimulatorRun]:
        """:meth:`simulate_addresses` with ``x0`` given as values (copied into the new run's
        block) and ``addresses`` those of the other four arrays (plant_sim, plant_ctrl,
        gains, refp).  The caller has checked every argument."""
        run = SimulatorRun(n_steps + 1, self.nx)
        o = run._logs + 6
        run._buf[o:o + self.nx] = x0
        status = self._sim(controller, reference, run.x0_address, *addresses, dt, n_steps,
                           hold, u_max, *run.pointers, *run.tail)
        return status, run

    def simulate_logs(self, controller: int, reference: int, x0, addresses, dt: float,
                      n_steps: int, hold: int, u_max: float) -> tuple[int, list, tuple]:
        """:meth:`simulate_run`, returning ``(status, metrics, logs)``: the five metrics as
        floats (final_error, rms_error, max_abs_u, energy, t_stop) and the views
        ``(t, x, u, xref, energy)`` of the rows written.

        Short runs (at most :data:`POOL_ROWS` rows) reuse a pooled block once the views
        of its previous logs are gone (:class:`RunPool`); the metrics and the row count
        are zeroed before each call, as in a new block.  ``addresses`` may be integers or
        ``c_void_p`` (:func:`c_addresses`: passed without conversion).
        """
        rows = n_steps + 1
        if rows > POOL_ROWS:
            status, run = self.simulate_run(controller, reference, x0, addresses, dt, n_steps,
                                            hold, u_max)
            return status, run.metrics.tolist(), run.logs(run.rows_written())
        key = (controller, reference, dt, n_steps, hold, u_max)
        entry = self._heads.get(key)
        if entry is None:  # ids (a Python int goes as a C int) and scalars, made once
            if len(self._heads) >= 64:
                self._heads.clear()
            entry = self._heads[key] = ((int(controller), int(reference)), tuple(
                t(v) for t, v in zip(_SCALARS, (dt, n_steps, hold, u_max))))
        for a in addresses:  # the unprototyped call would pass an int as a C int
            if type(a) is not _vp:
                addresses = c_addresses(addresses)
                break
        run = _POOL.take(rows, self.nx)
        try:
            x0_ptr, outputs, head, offset = run.c_args
            # metrics, n_rows (0.0 has the bits of a C long 0) and x0, in one write
            head.pack_into(run._buf, offset, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *x0)
            call = run.last_call  # the argument tuple, again for the same entry and addresses
            if call is None or call[0] is not entry or call[1] is not addresses:
                call = run.last_call = (entry, addresses, (*entry[0], x0_ptr, *addresses,
                                                           *entry[1], *outputs))
            status = self._sim_raw(*call[2])
            *metrics, k = _METRICS_ROWS.unpack_from(run._buf, offset)
            logs = run.pooled_logs(k)
        finally:
            run.busy = False  # free again once the views of these logs are gone
        return status, metrics, logs

    def simulate_batch(self, controller: int, reference: int, x0, plant_sim, plant_ctrl, gains,
                       refp, dt: float, n_steps: int, hold: int, u_max: float
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Call ``<prefix>simulate_batch`` on k rows; return ``(metrics (k, 5), status (k,))``."""
        if self._simb is None:
            raise ValueError("only the double-precision library contains the simulator")
        dt, n_steps, hold, u_max = self._sim_scalars(controller, reference, dt, n_steps, hold,
                                                     u_max)
        arrays = [np.ascontiguousarray(a, dtype=np.float64)
                  for a in (x0, plant_sim, plant_ctrl, gains, refp)]
        k = arrays[0].shape[0] if arrays[0].ndim == 2 else -1
        for a, n, nm in zip(arrays, self._sim_lengths(controller, reference), SIM_ARRAYS):
            if a.shape != (max(k, 0), n):  # the C reads k rows of n values from each
                raise ValueError(f"simulate_batch: {nm} must have shape (k, {n}) with k = "
                                 f"{'x0.shape[0]' if k >= 0 else 'rows of a 2-D x0'}, got "
                                 f"{a.shape}")
        out, st = np.zeros((k, 5)), np.zeros(k, dtype=np.intc)
        self._simb(k, int(controller), int(reference), *map(_p, arrays), dt, n_steps,
                   hold, u_max, _p(out), st.ctypes.data_as(_iptr))
        return out, st

    def _p(self, arr: np.ndarray):
        return arr.ctypes.data_as(self._ptr)

    def _meaning(self, status: int) -> str:
        return self.status_meaning.get(status, "unknown status")

    def n_out(self, name: str) -> int:
        return len(self.functions[name]["outputs"])

    def call(self, name: str, *inputs) -> np.ndarray:
        """Evaluate ``maglev_<name>`` at one point; raise on a nonzero status."""
        f = self.functions[name]
        if len(inputs) != len(f["inputs"]):
            raise ValueError(f"maglev_{name} takes {len(f['inputs'])} inputs "
                             f"({', '.join(i['name'] for i in f['inputs'])}), got {len(inputs)}")
        args = [as_c_array(a, spec["length"], dtype=self.dtype) for a, spec in zip(inputs, f["inputs"])]
        out = np.zeros(self.n_out(name), dtype=self.dtype)
        s = getattr(self._lib, f["name"])(*map(self._p, args), self._p(out))
        if s != 0:
            raise MaglevStatusError(f["name"], s, self._meaning(s))
        return out

    def call_status(self, name: str, *inputs, fill: float = np.nan) -> tuple[int, np.ndarray]:
        """Like :meth:`call` but return ``(status, out)``; ``out`` starts as ``fill``."""
        f = self.functions[name]
        args = [as_c_array(a, spec["length"], dtype=self.dtype) for a, spec in zip(inputs, f["inputs"])]
        out = np.full(self.n_out(name), fill, dtype=self.dtype)
        s = getattr(self._lib, f["name"])(*map(self._p, args), self._p(out))
        return s, out

    def batch(self, name: str, *inputs, check: bool = True, fill: float = np.nan):
        """Evaluate ``maglev_<name>_batch`` on n points (each input has n rows).

        A 1-D input of the single-point length is broadcast to all rows.

        Returns
        -------
        out : ndarray (n, n_out)
            Rows of failed points keep ``fill``.
        status : ndarray of int (n,)
        """
        f = self.functions[name]
        n = max(np.asarray(a).reshape(-1, spec["length"]).shape[0]
                for a, spec in zip(inputs, f["inputs"]))
        args = []
        for a, spec in zip(inputs, f["inputs"]):
            arr = np.asarray(a, dtype=self.dtype).reshape(-1, spec["length"])
            if arr.shape[0] == 1 and n > 1:
                arr = np.broadcast_to(arr, (n, spec["length"]))
            args.append(as_c_array(arr, spec["length"], n, dtype=self.dtype))
        out = np.full((n, self.n_out(name)), fill, dtype=self.dtype)
        status = np.zeros(n, dtype=np.intc)
        getattr(self._lib, f["name"] + "_batch")(n, *map(self._p, args), self._p(out),
                                                 status.ctypes.data_as(_iptr))
        if check and status.any():
            i = int(np.flatnonzero(status)[0])
            raise MaglevStatusError(f["name"] + "_batch", int(status[i]),
                                    self._meaning(int(status[i])), index=i)
        return out, status


@cache
def _load(path: str, manifest_file: str, precision: str) -> MaglevLibrary:
    return MaglevLibrary(Path(path), json.loads(Path(manifest_file).read_text()), precision)


def manifest_path(generated_dir: Path | None = None, plant=None) -> Path:
    """The manifest of ``plant`` in ``generated_dir``."""
    p = get_plant(plant)
    g = Path(generated_dir or default_generated_dir())
    return g / ("manifest.json" if p is default_plant() else f"manifest_{p.name}.json")


def load_library(generated_dir: Path | None = None, precision: str = "double",
                 plant=None) -> MaglevLibrary:
    """Find (prebuilt or cached by content hash) or build, and load, a plant's library.

    ``precision="float"`` loads the single-precision API (``<prefix>f_*``, float32 arrays);
    only the double library contains the simulator.  Memoised per process: the second
    call costs a dictionary look-up and a few ``stat`` calls.  A library the loader refuses
    (``OSError``) is compiled again once (``build_library(..., force=True)``).
    """
    g = Path(generated_dir or default_generated_dir())
    stem = get_plant(plant).file_stem
    path = build_library(g, precision=precision, stem=stem)
    manifest = str(manifest_path(g, plant))
    try:
        return _load(str(path), manifest, precision)
    except OSError as err:  # a damaged library (e.g. truncated) that dlopen refuses: rebuild once
        if isinstance(err, FileNotFoundError):
            raise
        path = build_library(g, precision=precision, stem=stem, force=True)
        return _load(str(path), manifest, precision)


@cache
def _host_libm():
    """The host's C math library, with ``sinf``/``cosf``/``sin``/``cos`` declared once."""
    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    for nm, t in (("sinf", ctypes.c_float), ("cosf", ctypes.c_float), ("sin", ctypes.c_double),
                  ("cos", ctypes.c_double)):
        getattr(libm, nm).argtypes = [t]
        getattr(libm, nm).restype = t
    return libm


def host_libm_sincos(x, precision: str = "double") -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine of every element of ``x`` computed by the host's C libm.

    Parameters
    ----------
    x : array_like
        Arguments (radians); flattened.
    precision : {"double", "float"}
        ``"double"`` calls ``sin``/``cos``; ``"float"`` rounds each argument to float and
        calls ``sinf``/``cosf``.

    Returns
    -------
    sin, cos : ndarray (n,)
        float64, or float32 for ``precision="float"``: the bit patterns libm returned
        (unlike ``numpy.sin``, which may use its own implementation).
    """
    if precision not in ("double", "float"):
        raise ValueError(f"precision must be 'double' or 'float', got {precision!r}")
    libm = _host_libm()
    single = precision == "float"
    dtype = np.float32 if single else np.float64
    fs, fc = (libm.sinf, libm.cosf) if single else (libm.sin, libm.cos)
    vals = np.asarray(x, dtype=dtype).reshape(-1)
    s = np.array([fs(float(a)) for a in vals], dtype=dtype)
    c = np.array([fc(float(a)) for a in vals], dtype=dtype)
    return s, c
