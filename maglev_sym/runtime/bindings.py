"""ctypes bindings to the compiled library, driven by ``generated/manifest.json``.

:func:`load_library` loads a plant's library once per process as a :class:`MaglevLibrary`:
every signature declared from the manifest at load, the generated functions and the
simulator as methods; a checked call raises :class:`MaglevStatusError` (a ``ValueError``
naming the function, the status and, for batch calls, the first failing point).  The memory
of the calls: :mod:`.c_memory`; the checks of the limited and tick-count entry points:
:mod:`.limits`, :mod:`.ticks`; the firmware API: :mod:`.firmware_bindings`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
from functools import cache
from pathlib import Path

import numpy as np

from ..plants import default_plant, get_plant
from .arguments import real, step_count
from .build import build_library, default_generated_dir
from .c_memory import POOL_ROWS, RunPool, SimulatorRun, as_c_array, c_addresses

__all__ = ["MaglevStatusError", "MaglevLibrary", "load_library", "manifest_path", "SIM_ARRAYS",
           "host_libm_sincos"]

_dptr, _iptr = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
_vp = ctypes.c_void_p
_SCALARS = (ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double)  # dt n hold u_max
#: the simulator's input arrays, in argument order (for messages)
SIM_ARRAYS = ("x0", "plant_sim", "plant_ctrl", "gains", "refp")
#: the log blocks of :meth:`MaglevLibrary.simulate_logs` (per thread)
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
        self.path, self.manifest, self.precision = Path(path), manifest, precision
        self.dtype = np.float64 if precision == "double" else np.float32
        self._ptr = ctypes.POINTER(ctypes.c_double if precision == "double" else ctypes.c_float)
        prefix = manifest["prefix"] if precision == "double" else manifest["float_prefix"]
        self._lib = self.handle = ctypes.CDLL(str(path))  # handle: for firmware_bindings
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
        #: reference -> the name of its tick-count entry point (``<prefix>ref_<name>_ticks``)
        self.tick_functions = {}
        for f in manifest.get("tick_functions", []):
            name = prefix + f["name"].removeprefix(manifest["prefix"])
            fn = getattr(self._lib, name)
            fn.argtypes = [ctypes.POINTER(ctypes.c_uint32), self._ptr, self._ptr, self._ptr]
            fn.restype = ctypes.c_int
            self.tick_functions[f["kind"]] = name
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
        run.write_x0(x0)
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
            return run.pooled_call(self._sim_raw, entry, addresses, x0)
        finally:
            run.busy = False  # free again once the views of these logs are gone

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

    def ticks_status(self, reference: str, ticks: int, tick: float, refp
                     ) -> tuple[int, np.ndarray]:
        """``<prefix>ref_<reference>_ticks`` at one point, unchecked (see
        :func:`maglev_sym.runtime.ticks.call_ticks`, which checks the arguments first).

        Parameters
        ----------
        reference : str
            A key of :attr:`tick_functions`.
        ticks : int
            The tick count (passed as a ``uint32_t``).
        tick, refp : float, sequence of float
            The tick period (s) and the reference's parameters.

        Returns
        -------
        status : int
        out : numpy.ndarray
            ``(d0, d1, d2, d3)`` in the library's precision.
        """
        fn = getattr(self._lib, self.tick_functions[reference])
        n_out = len(self.functions[f"ref_{reference}"]["outputs"])
        tick_a = np.array([tick], dtype=self.dtype)
        ref_a = np.ascontiguousarray(np.asarray(refp, dtype=self.dtype))
        out = np.zeros(n_out, dtype=self.dtype)
        s = fn(ctypes.byref(ctypes.c_uint32(ticks)), self._p(tick_a), self._p(ref_a),
               self._p(out))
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
    try:  # AttributeError: the library lacks a function its manifest declares
        return MaglevLibrary(Path(path), json.loads(Path(manifest_file).read_text()), precision)
    except AttributeError as err:
        raise ValueError(f"the library {path} does not match {manifest_file}: {err}") from None


def manifest_path(generated_dir: Path | None = None, plant=None) -> Path:
    """The manifest of ``plant`` in ``generated_dir``."""
    p, g = get_plant(plant), Path(generated_dir or default_generated_dir())
    return g / ("manifest.json" if p is default_plant() else f"manifest_{p.name}.json")


def load_library(generated_dir: Path | None = None, precision: str = "double",
                 plant=None) -> MaglevLibrary:
    """Find (prebuilt or cached, its SHA-256 checked) or build, and load, a plant's library.

    ``precision="float"``: the float32 API (``<prefix>f_*``); only the double library has the simulator.
    Memoised per process (a dict look-up, a few ``stat`` calls).  A library dlopen refuses is rebuilt once;
    ValueError (one line): an untrusted cache (``UntrustedCacheError``), a function missing from the library.
    """
    g = Path(generated_dir or default_generated_dir())
    stem = get_plant(plant).file_stem
    path = build_library(g, precision=precision, stem=stem)
    manifest = str(manifest_path(g, plant))
    try:
        return _load(str(path), manifest, precision)
    except FileNotFoundError:
        raise
    except OSError:  # dlopen refuses a library that passed its checks: rebuild once (force=True)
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
