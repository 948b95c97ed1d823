"""ctypes bindings to the compiled library, driven by ``generated/manifest.json``.

Signatures are declared once, at load.  Every call checks the C status and
turns a nonzero one into :class:`MaglevStatusError` (a ``ValueError``) that names
the function, the status and, for batch calls, the first failing point.
"""

from __future__ import annotations

import ctypes
import json
from functools import cache
from pathlib import Path

import numpy as np

from .build import build_library, default_generated_dir

__all__ = ["MaglevStatusError", "MaglevLibrary", "load_library", "SIM_STATUS"]

_dptr = ctypes.POINTER(ctypes.c_double)
_iptr = ctypes.POINTER(ctypes.c_int)
_lptr = ctypes.POINTER(ctypes.c_long)

#: extra stop reasons of the simulator (maglev_sim.h)
SIM_STATUS = {8: ("MAGLEV_SIM_BLOWUP", "|x2|, |x3| or |u| exceeded the blow-up bound 1e6"),
              9: ("MAGLEV_SIM_BADARG", "invalid simulator argument")}


class MaglevStatusError(ValueError):
    """A generated C function returned a nonzero status."""

    def __init__(self, function: str, status: int, meaning: str, index: int | None = None):
        self.function, self.status, self.index = function, status, index
        where = "" if index is None else f" at point {index}"
        super().__init__(f"{function}{where} returned status {status}: {meaning}")


def _as_c(a, n_cols: int, n_rows: int | None = None, dtype=np.float64) -> np.ndarray:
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
        prefix = "maglev_" if precision == "double" else "maglevf_"
        self._lib = ctypes.CDLL(str(path))
        self.functions = {}
        for f in manifest["functions"]:
            short = f["name"][len("maglev_"):]
            self.functions[short] = dict(f, name=prefix + short)
        self.status_meaning = {v["value"]: f"{k}: {v['meaning']}"
                               for k, v in manifest["status_codes"].items()}
        for code, (name, doc) in SIM_STATUS.items():
            self.status_meaning[code] = f"{name}: {doc}"
        self.status_name = {v["value"]: k for k, v in manifest["status_codes"].items()}
        self.status_name.update({c: n for c, (n, _) in SIM_STATUS.items()})
        for f in self.functions.values():
            nin = len(f["inputs"])
            fn = getattr(self._lib, f["name"])
            fn.argtypes = [self._ptr] * (nin + 1)
            fn.restype = ctypes.c_int
            bfn = getattr(self._lib, f["name"] + "_batch")
            bfn.argtypes = [ctypes.c_long] + [self._ptr] * (nin + 1) + [_iptr]
            bfn.restype = ctypes.c_long
        if precision == "float":
            self.raw = self._lib
            return
        sim = self._lib.maglev_simulate
        sim.argtypes = [ctypes.c_int, ctypes.c_int] + [_dptr] * 5 + [
            ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double] + [_dptr] * 5 + [
            _lptr, _dptr]
        sim.restype = ctypes.c_int
        simb = self._lib.maglev_simulate_batch
        simb.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_int] + [_dptr] * 5 + [
            ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double, _dptr, _iptr]
        simb.restype = ctypes.c_long
        self.raw = self._lib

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
        args = [_as_c(a, spec["length"], dtype=self.dtype) for a, spec in zip(inputs, f["inputs"])]
        out = np.zeros(self.n_out(name), dtype=self.dtype)
        s = getattr(self._lib, f["name"])(*map(self._p, args), self._p(out))
        if s != 0:
            raise MaglevStatusError(f["name"], s, self._meaning(s))
        return out

    def call_status(self, name: str, *inputs, fill: float = np.nan) -> tuple[int, np.ndarray]:
        """Like :meth:`call` but return ``(status, out)``; ``out`` starts as ``fill``."""
        f = self.functions[name]
        args = [_as_c(a, spec["length"], dtype=self.dtype) for a, spec in zip(inputs, f["inputs"])]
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
            args.append(_as_c(arr, spec["length"], n, dtype=self.dtype))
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
def _load(path: str, manifest_path: str, precision: str) -> MaglevLibrary:
    return MaglevLibrary(Path(path), json.loads(Path(manifest_path).read_text()), precision)


def load_library(generated_dir: Path | None = None, precision: str = "double") -> MaglevLibrary:
    """Build (if needed, cached by content hash) and load the library of ``generated_dir``.

    ``precision="float"`` loads the single-precision API (``maglevf_*``, float32 arrays);
    only the double library contains the simulator.
    """
    g = Path(generated_dir or default_generated_dir())
    path = build_library(g, precision=precision)
    return _load(str(path), str(g / "manifest.json"), precision)
