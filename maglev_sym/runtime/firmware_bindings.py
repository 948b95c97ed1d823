"""The firmware API through ctypes: a controller's init / step / reset, the sine oscillator
and the plant's RK4 advance (``generated/<stem>_fw.c``, ``<stem>_fw_f32.c``).

The structs are declared here from the same declarations the generator prints them from
(the plant's parameter vector, the gain vectors, the measured states), so a field added to
a declaration is a field of both; the contexts are opaque buffers of the size the library
reports (``<prefix><controller>_ctx_size``).  A nonzero status of init is a ValueError;
``step_status`` returns the status of a step, ``step`` raises it.
"""

from __future__ import annotations

import ctypes
import math
from functools import cache

import numpy as np

from ..controllers import get_controller
from ..plants import get_plant
from ..references import DERIVATIVE_NAMES, REFERENCES
from ..spec.status import STATUS_TABLE
from .bindings import MaglevStatusError, load_library

__all__ = ["FirmwareController", "SineOscillator", "plant_advance", "measured_indices",
           "fw_struct"]

_CT = {"double": ctypes.c_double, "float": ctypes.c_float}


def measured_indices(plant) -> tuple[int, ...]:
    """The indices of the states ``plant`` measures, in state order (``Plant.measured_indices``)."""
    return plant.measured_indices


@cache
def fw_struct(kind: str, plant_name: str, controller: str | None, precision: str) -> type:
    """The ctypes Structure of one named struct of the firmware API.

    ``kind``: ``"plant"``, ``"meas"``, ``"ref"``, ``"limits"``, ``"sine"`` or ``"gains"``
    (of ``controller``).
    """
    plant, T = get_plant(plant_name), _CT[precision]
    names = {
        "plant": lambda: plant.params.names,
        "meas": lambda: [plant.state[i].name for i in measured_indices(plant)],
        "ref": lambda: DERIVATIVE_NAMES[:plant.n + 1],
        "limits": lambda: ("u_max", "observer_bandwidth"),
        "sine": lambda: REFERENCES["sine"].vector.names,
        "gains": lambda: get_controller(controller).gains.names,
    }[kind]()
    return type(f"{plant.name}_{kind}", (ctypes.Structure,), {"_fields_": [(n, T) for n in names]})


def _fill(cls, values, what: str):
    names = [n for n, _ in cls._fields_]
    v = np.asarray(values, dtype=float).ravel()
    if v.size != len(names):
        raise ValueError(f"{what} needs {len(names)} values ({', '.join(names)}), got {v.size}")
    return cls(*[float(a) for a in v])


def _meaning(code: int) -> str:
    return STATUS_TABLE[code].meaning if 0 <= code < len(STATUS_TABLE) else "unknown status"


class FirmwareController:
    """One controller's firmware API: init once, then one ``step`` per sample.

    Parameters
    ----------
    controller : str
        A registered controller.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    precision : {"double", "float"}
        The double API (``maglev_*``) or the float one (``maglevf_*``).
    params, gains : sequence of float, optional
        The controller's model of the plant and its gains (defaults: the declared ones).
    u_max : float, optional
        Voltage limit, V (None: no limit).
    observer_bandwidth : float, optional
        rad/s (default: the plant's ``observer_bandwidth``).
    sample_period : float
        Ts, s.

    Raises
    ------
    ValueError
        A status of init other than OK, with its meaning.
    """

    def __init__(self, controller: str, plant=None, *, precision: str = "double",
                 params=None, gains=None, u_max=None, observer_bandwidth=None,
                 sample_period: float = 1e-3, generated_dir=None):
        self.plant = get_plant(plant)
        self.controller = get_controller(controller)
        self.precision = precision
        lib = load_library(generated_dir, precision, self.plant)
        self._lib = lib.handle
        T = _CT[precision]
        pname, cname = self.plant.name, self.controller.name
        self._prefix = self.plant.prefix if precision == "double" else self.plant.float_prefix
        self.n_states = self.plant.n + len(self.controller.states)
        self._meas_t = fw_struct("meas", pname, None, precision)
        self._ref_t = fw_struct("ref", pname, None, precision)
        fn = self._function
        size = fn("ctx_size", [], ctypes.c_size_t)()
        self._ctx = ctypes.create_string_buffer(int(size))
        self._init = fn("init", [ctypes.c_void_p] * 4 + [T])
        self._step = fn("step", [ctypes.c_void_p] * 4)
        self._reset = fn("reset", [ctypes.c_void_p])
        self._state = fn("state", [ctypes.c_void_p] * 2)
        self._u = T(0.0)
        plant_v = self.plant.params.defaults if params is None else params
        gains_v = self.controller.gains_for(self.plant).as_array() if gains is None else gains
        self.plant_struct = _fill(fw_struct("plant", pname, None, precision), plant_v, "params")
        self.gains_struct = _fill(fw_struct("gains", pname, cname, precision), gains_v, "gains")
        bw = self.plant.observer_bandwidth if observer_bandwidth is None else observer_bandwidth
        self.limits_struct = fw_struct("limits", pname, None, precision)(
            math.inf if u_max is None else float(u_max), float(bw))
        self.sample_period = float(sample_period)
        s = self._init(self._ctx, ctypes.byref(self.plant_struct), ctypes.byref(self.gains_struct),
                       ctypes.byref(self.limits_struct), T(self.sample_period))
        if s != 0:
            raise ValueError(f"{self._prefix}{cname}_init returned status {s}: {_meaning(s)}")

    def _function(self, what: str, argtypes, restype=ctypes.c_int):
        f = getattr(self._lib, f"{self._prefix}{self.controller.name}_{what}")
        f.argtypes, f.restype = argtypes, restype
        return f

    def step_status(self, y, ref) -> tuple[int, float]:
        """(status, u) of one step with the measurements ``y`` and the reference ``ref``
        (y*, y*', ...); u is NaN where the status is not OK (the context is unchanged)."""
        ys = self._meas_t(*[float(v) for v in y])
        rs = self._ref_t(*[float(v) for v in ref])
        s = self._step(self._ctx, ctypes.byref(ys), ctypes.byref(rs), ctypes.byref(self._u))
        return s, (float(self._u.value) if s == 0 else math.nan)

    def step(self, y, ref) -> float:
        """u of one step; MaglevStatusError on a status other than OK."""
        s, u = self.step_status(y, ref)
        if s != 0:
            raise MaglevStatusError(f"{self._prefix}{self.controller.name}_step", s, _meaning(s))
        return u

    def reset(self) -> None:
        """Clear the observer and the controller's states (the parameters stay)."""
        s = self._reset(self._ctx)
        if s != 0:
            raise MaglevStatusError(f"{self._prefix}{self.controller.name}_reset", s, _meaning(s))

    def state(self) -> np.ndarray:
        """The state the last successful step used (measured and estimated), then z."""
        out = (_CT[self.precision] * self.n_states)()
        s = self._state(self._ctx, out)
        if s != 0:
            raise MaglevStatusError(f"{self._prefix}{self.controller.name}_state", s, _meaning(s))
        return np.array(out[:], dtype=float)

    def context_bytes(self) -> bytes:
        """A copy of the context (a test compares it before and after a refused step)."""
        return self._ctx.raw


class SineOscillator:
    """The incremental sine reference of the firmware API (``<prefix>fw_sine_osc_*``)."""

    def __init__(self, sine, sample_period: float, plant=None, precision: str = "double",
                 generated_dir=None):
        self.plant = get_plant(plant)
        lib = load_library(generated_dir, precision, self.plant).handle
        p = self.plant.prefix if precision == "double" else self.plant.float_prefix
        T = _CT[precision]
        self._osc = ctypes.create_string_buffer(256)
        self._init = getattr(lib, f"{p}fw_sine_osc_init")
        self._init.argtypes, self._init.restype = [ctypes.c_void_p, ctypes.c_void_p, T], ctypes.c_int
        self._next = getattr(lib, f"{p}fw_sine_osc_next")
        self._next.argtypes, self._next.restype = [ctypes.c_void_p] * 2, ctypes.c_int
        self._ref = fw_struct("ref", self.plant.name, None, precision)()
        st = fw_struct("sine", self.plant.name, None, precision)(*[float(v) for v in sine])
        s = self._init(self._osc, ctypes.byref(st), T(sample_period))
        if s != 0:
            raise ValueError(f"{p}fw_sine_osc_init returned status {s}: {_meaning(s)}")

    def next(self) -> np.ndarray:
        """The reference (y*, y*', ...) at this sample; the oscillator then advances."""
        s = self._next(self._osc, ctypes.byref(self._ref))
        if s != 0:
            raise MaglevStatusError("fw_sine_osc_next", s, _meaning(s))
        return np.array([getattr(self._ref, n) for n, _ in self._ref._fields_])


def plant_advance(x, u: float, params, dt: float, n_sub: int = 1, plant=None,
                  generated_dir=None) -> tuple[int, np.ndarray]:
    """(status, x after n_sub RK4 steps of dt with u held) through the generated C."""
    pl = get_plant(plant)
    f = _advance_function(str(generated_dir or ""), pl.name)
    st = fw_struct("plant", pl.name, None, "double")(*[float(v) for v in params])
    xin = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty(pl.n)
    s = f(xin.ctypes.data, float(u), ctypes.byref(st), float(dt), int(n_sub), out.ctypes.data)
    return s, out


@cache
def _advance_function(generated_dir: str, plant_name: str):
    pl = get_plant(plant_name)
    lib = load_library(generated_dir or None, "double", pl).handle
    f = getattr(lib, f"{pl.prefix}fw_plant_advance")
    f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_double,
                  ctypes.c_long, ctypes.c_void_p]
    f.restype = ctypes.c_int
    return f
