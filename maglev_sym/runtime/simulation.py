"""The simulation API: :func:`simulate` runs a closed loop on the generated C
(or on the Python reference simulator) and returns a :class:`SimulationResult`.
"""

from __future__ import annotations

import math
import sys
import threading
from dataclasses import dataclass, field
from functools import cache, lru_cache

import numpy as np
import sympy as sp

from ..controllers import controller_id, default_gains, get_controller
from ..plants import Plant, default_plant, get_plant
from ..references import get_reference, reference_id
from ..references import t as REF_TIME
from ..spec.status import stop_reasons
from ..symbolic.equilibrium import equilibrium_state
from .arguments import check_run_size, hold_of, instance_of, n_steps_of, real, real_values
from .bindings import load_library
from .c_memory import c_addresses
from .firmware_sim import FIRMWARE_BACKENDS, run_firmware
from .frames import to_pandas, to_xarray
from .parameters import PlantParams, plant_params_class
from .sensor import SensorModel
from .twin import simulate_python

__all__ = ["simulate", "SimulationResult", "STOP_REASONS", "resolve_inputs", "n_steps_of",
           "hold_of", "stop_reasons_of"]


def stop_reasons_of(plant: Plant | str | None = None) -> dict[int, tuple[str, str]]:
    """Stop reason code -> (name, explanation) for ``plant`` (from the status table)."""
    return _stop_reasons(get_plant(plant).name)


@cache
def _stop_reasons(plant_name: str) -> dict[int, tuple[str, str]]:
    return stop_reasons(get_plant(plant_name).status_text_fields())


@lru_cache(maxsize=1024)
def _array(value) -> tuple:
    """``value.as_array()`` of a frozen parameter dataclass (read-only) and its address (a
    ``c_void_p``: passed to the C as it is), cached (a ``PlantParams`` is immutable, so its
    array is too)."""
    a = value.as_array()
    a.flags.writeable = False
    return a, c_addresses((a.ctypes.data,))[0]


def _library(plant):
    """The loaded library of ``plant`` (memoised per process by
    :func:`maglev_sym.runtime.bindings.load_library`)."""
    return load_library(plant=plant)


#: stop reason code -> (name, explanation) of the beam-balance simulator
STOP_REASONS = stop_reasons_of(default_plant())


@dataclass
class SimulationResult:
    """Trajectory and metrics of one closed-loop run.

    Attributes
    ----------
    t, x, u, x1_ref, energy : ndarray
        One row per logged step from t = 0 (x has 3 columns; u is the input at the
        step start; energy is the cumulative int u^2 dt).
    status : str
        ``"completed"`` or the stop reason (see :data:`STOP_REASONS`).
    status_code : int
    t_stop : float
        Time of the evaluation that failed (t_final if completed).
    metrics : dict
        ``final_error``, ``rms_error``, ``max_abs_u``, ``energy``.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    x1_ref: np.ndarray
    energy: np.ndarray
    status: str
    status_code: int
    t_stop: float
    metrics: dict = field(default_factory=dict)
    controller: str = ""
    reference: str = ""
    plant: str = "beam_balance"

    @property
    def completed(self) -> bool:
        return self.status_code == 0

    @property
    def reason(self) -> str:
        return stop_reasons_of(self.plant)[self.status_code][1]

    def to_pandas(self):
        """This result as a pandas.DataFrame (see :func:`maglev_sym.runtime.interop.to_pandas`)."""
        return to_pandas(self)

    def to_xarray(self):
        """This result as an xarray.Dataset (see :func:`maglev_sym.runtime.interop.to_xarray`)."""
        return to_xarray(self)


class _Setup:
    """What a run needs that depends only on (plant, controller, reference): resolved once
    per process (registries, classes, ids, default values and their C arrays)."""

    def __init__(self, controller, reference, plant):
        if not (plant is None or isinstance(plant, (str, Plant))):
            raise ValueError(f"plant must be a registered plant name or a Plant, got "
                             f"{type(plant).__name__} {plant!r}")
        self.plant = plant = get_plant(plant)
        self.ctrl = get_controller(controller)
        self.ref = get_reference(reference)
        self.name, self.ref_name = self.ctrl.name, self.ref.name
        self.cid, self.rid = controller_id(self.name), reference_id(self.ref_name)
        self.nx = plant.n
        self.x0_labels = ", ".join(f"{f.name} {f.unit}" for f in plant.state)
        self.pcls = PlantParams if plant is default_plant() else plant_params_class(plant)
        self.gcls, self.rcls = self.ctrl.gains_dataclass, self.ref.dataclass
        self.has_omega = "omega" in self.ctrl.gains.names
        self.x0 = None  # the default x0 of the default parameters: see rest_state
        self.params = self.pcls()
        self.gains = default_gains(self.ctrl, plant)
        self.refp = self.rcls(*plant.default_reference(self.ref))
        self.reasons = stop_reasons_of(plant)
        self.lib = None
        self.default_arrays = {id(v): _array(v) for v in (self.params, self.gains, self.refp)}
        self.defaults = (self.params, self.params, self.gains, self.refp)
        self.default_addresses = tuple(a for _, a in self.arrays(self.defaults))

    def rest_state(self, params, refp) -> tuple[float, ...]:
        """The default x0: at rest at the reference's start y*(0), with the current that
        holds the simulated plant (``params``) there (:func:`equilibrium_state`)."""
        default = params is self.params and refp is self.refp
        if default and self.x0 is not None:
            return self.x0
        y0 = _reference_start(self.ref)(*refp.as_array())
        try:
            x0 = equilibrium_state(float(y0), params, self.plant)
        except ValueError as exc:
            raise ValueError(f"x0: the default, at rest at the reference's start "
                             f"{float(y0):g}, does not exist ({exc}); give x0") from None
        if default:
            self.x0 = x0
        return x0

    def arrays(self, values) -> list:
        """``_array`` of each value (the defaults' without hashing them)."""
        d = self.default_arrays
        return [d[id(v)] if id(v) in d else _array(v) for v in values]

    def addresses(self, values) -> tuple[list | None, list]:
        """``(keep, addresses)``: the C addresses of the ``arrays`` of ``values``; the caller
        holds ``keep`` during the call (an LRU eviction by another thread must not free
        an array the C is reading; the defaults' are held by this setup)."""
        d = self.defaults
        if values[0] is d[0] and values[1] is d[1] and values[2] is d[2] and values[3] is d[3]:
            return None, self.default_addresses
        keep = self.arrays(values)
        return keep, [a for _, a in keep]


_SETUPS: dict = {}


def _setup(controller, reference, plant) -> _Setup:
    key = (controller, reference, plant)
    try:
        s = _SETUPS.get(key)
    except TypeError:  # unhashable (a list...): _Setup raises the ValueError
        return _Setup(controller, reference, plant)
    if s is None:
        s = _SETUPS[key] = _Setup(controller, reference, plant)
    return s


@cache
def _reference_start(ref):
    """y*(0) of ``ref`` as a function of its parameter values."""
    start = ref.derivatives()[0].subs(REF_TIME, 0)
    return sp.lambdify(list(ref.vector.symbols), start, modules="numpy")


def _resolve(s: _Setup, x0, params, gains, omega, reference_params, controller_params):
    """The checked inputs of a run (see :func:`resolve_inputs`; x0 as a tuple of floats)."""
    x0 = None if x0 is None else real_values(x0, "x0", s.nx, s.x0_labels)
    params = s.params if params is None else instance_of(params, s.pcls, "params",
                                                         "the plant's defaults")
    cparams = params if controller_params is None else instance_of(
        controller_params, s.pcls, "controller_params", "params: no model error")
    gains = s.gains if gains is None else instance_of(
        gains, s.gcls, f"gains of the {s.name} controller", "its defaults")
    if omega is not None:
        w = real(omega, "omega", minimum=0.0)
        if not s.has_omega:
            if w != 1.0:
                raise ValueError(f"omega applies to controllers with an omega gain, not "
                                 f"{s.name!r}")
        elif w != gains.omega:
            gains = gains.replace(omega=w)
    refp = s.refp if reference_params is None else instance_of(
        reference_params, s.rcls, f"reference_params of {s.ref_name!r}", "its defaults")
    return (s.rest_state(params, refp) if x0 is None else x0), params, cparams, gains, refp


def resolve_inputs(controller, reference, x0, params, gains, omega, reference_params,
                   controller_params, plant=None):
    """Validate names and fill defaults; return ``(x0, params, controller_params, gains, ref)``.

    ``controller`` and ``reference`` are registry names; the parameter objects default to
    the plant's (the paper's for the beam balance).  Only ``None`` means a default: any
    other value must be of the declared type (ValueError naming the argument otherwise).
    """
    x0, *rest = _resolve(_setup(controller, reference, plant), x0, params, gains, omega,
                         reference_params, controller_params)
    return (np.array(x0), *rest)


#: runs longer than this many steps call the C simulator in a worker thread, so that
#: Ctrl-C (KeyboardInterrupt) reaches the caller at once (a thread costs ~50 us: short
#: runs call it directly)
THREAD_STEPS = 50_000
#: how often the waiting main thread wakes up (s)
_POLL = 0.05


def _call_c(s: _Setup, x0, values, dt, n, hold, u_max):
    """``(status, metrics, logs)`` of the C simulator (see ``MaglevLibrary.simulate_logs``)."""
    lib = s.lib
    if lib is None:
        lib = s.lib = _library(s.plant)
    if n <= THREAD_STEPS:
        keep, addresses = s.addresses(values)
        out = lib.simulate_logs(s.cid, s.rid, x0, addresses, dt, n, hold, u_max)
        del keep  # alive until the C call returned
        return out
    # the thread holds the parameter objects, whose cached arrays (_array) it reads: their
    # memory must outlive the C call even if the caller is interrupted; the C code keeps
    # no global state, so an abandoned run does not disturb the next one
    arrays = s.arrays(values)
    args = (s.cid, s.rid, x0, [a for _, a in arrays], dt, n, hold, u_max)
    out = []
    worker = threading.Thread(target=lambda keep: out.append(lib.simulate_run(*args)),
                              args=((values, arrays),), daemon=True, name="maglev-simulate")
    worker.start()
    while worker.is_alive():
        worker.join(_POLL)
    if not out:
        raise RuntimeError("the simulator thread ended without a result")
    status, run = out[0]
    return status, run.metrics.tolist(), run.logs(run.rows_written())


def _metrics(X, U, XR, E) -> dict:
    """The run's metrics from its logs (the C simulator computes the same in C)."""
    e = X[:, 0] - XR if len(XR) else np.zeros(0)
    return {"final_error": float(abs(e[-1])) if len(e) else math.nan,
            "rms_error": float(np.sqrt(np.mean(e**2))) if len(e) else math.nan,
            "max_abs_u": float(np.max(np.abs(U))) if len(U) else math.nan,
            "energy": float(E[-1]) if len(E) else 0.0}


def simulate(controller: str = "nested", reference: str = "sine", x0=None,
             t_final: float = 10.0, dt: float = 1e-3, backend: str = "c",
             params: PlantParams | None = None, gains=None, sample_period: float | None = None,
             u_max: float | None = None, *, omega: float | None = None,
             reference_params=None, controller_params: PlantParams | None = None,
             form: str = "derived", plant: str | Plant | None = None,
             sensor: SensorModel | None = None, observer_bandwidth: float | None = None
             ) -> SimulationResult:
    """Simulate the closed loop with fixed-step RK4.

    Parameters
    ----------
    controller : str
        A registered controller (``maglev_sym.controllers.controllers()``: ``"nested"``,
        ``"sliding"``, ...).
    reference : str
        A registered reference (``maglev_sym.references.REFERENCES``: ``"sine"``,
        ``"bezier"``); default ``"sine"``, the paper's sine (its Fig. 5).
    x0 : sequence of float, optional
        Initial state (beam balance: x1 rad, x2 rad/s, x3 A): a list, tuple or 1-D array
        of the plant's state size.  Default: at rest at the reference's start y*(0),
        with the current that holds the simulated plant (``params``) there,
        ``equilibrium_state(y*(0), params, plant)``: a run that completes.  The paper's
        printed start (-0.1, 0, 0.5), which stops early (docs/FINDINGS.md), is
        ``x0=maglev_sym.plants.default_plant().initial_state``.
    t_final, dt : float
        Horizon (>= 0) and RK4 step (> 0), s; t_final a multiple of dt.  The logs
        (``(t_final/dt + 1) * 7 * 8`` bytes) must fit in half the available memory.
    backend : {"c", "python", "firmware", "firmware_f32"}
        The generated C simulator, the Python twin (lambdified from the same spec), or the
        firmware loop (:mod:`.firmware_sim`): the generated step function a firmware
        calls (double or float), on the measurements only, with its observer.
    params : PlantParams, optional
        Plant parameters (the plant's defaults, the paper's for the beam balance).
    gains : the controller's gain dataclass, optional
        Controller gains (its declared defaults: the paper's).
    sample_period : float, optional
        Zero-order-hold period, s (a multiple of dt, at most t_final); None = controller
        at every stage.
    u_max : float, optional
        Voltage limit |u| <= u_max, V (finite, > 0); None = unlimited.
    omega : float, optional
        Bandwidth of the time-scaled nested controller (overrides ``gains.omega``).
    reference_params : BezierReference or SineReference, optional
    controller_params : PlantParams, optional
        Parameters the controller uses (default: ``params``, i.e. no model error).
    form : {"derived", "printed"}
        Python backend only: the paper's printed h, p instead of the derived ones.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    sensor : SensorModel, optional
        Firmware backends only: noise, ADC quantisation and delay of the measurements
        (default: exact).
    observer_bandwidth : float, optional
        Firmware backends only: rad/s (default: the plant's ``observer_bandwidth``).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Any invalid argument, named, with the reason: only ``None`` selects a default;
        numbers must be real (``int``, ``float``, NumPy scalars, 0-d arrays; not
        ``bool``, ``str`` or complex) and finite.
    KeyboardInterrupt
        Ctrl-C: a long C run is waited for in a worker thread, so the interrupt is raised
        within ~0.05 s (the abandoned C run finishes in the background).
    """
    s = _setup(controller, reference, plant)
    x0, params, cparams, gains, refobj = _resolve(s, x0, params, gains, omega,
                                                  reference_params, controller_params)
    n = n_steps_of(t_final, dt)
    dt = float(dt)
    hold = 0 if sample_period is None else hold_of(sample_period, dt, float(t_final))
    if u_max is not None:
        u_max = real(u_max, "u_max", minimum=0.0, unit="V (None: no limit)")
        if u_max < sys.float_info.min:  # the C simulator takes only a normal number
            raise ValueError(f"u_max = {u_max!r} V is subnormal: a voltage limit must be at "
                             f"least {sys.float_info.min!r} V (None: no limit)")
    if backend not in ("c", "python", *FIRMWARE_BACKENDS):
        raise ValueError(f"backend must be one of 'c', 'python', "
                         f"{', '.join(map(repr, FIRMWARE_BACKENDS))}, got {backend!r}")
    if backend not in FIRMWARE_BACKENDS and (sensor is not None or observer_bandwidth is not None):
        raise ValueError("sensor and observer_bandwidth apply to the firmware backends only "
                         f"({', '.join(map(repr, FIRMWARE_BACKENDS))}), not {backend!r}")
    if sensor is not None and not isinstance(sensor, SensorModel):
        raise ValueError(f"sensor must be a SensorModel, got {type(sensor).__name__}")
    if observer_bandwidth is not None:
        observer_bandwidth = real(observer_bandwidth, "observer_bandwidth", minimum=0.0)
    if form != "derived" and form != "printed":
        raise ValueError(f"form must be 'derived' or 'printed', got {form!r}")
    check_run_size(n, s.nx)
    values = (params, cparams, gains, refobj)
    if backend in FIRMWARE_BACKENDS:
        if form != "derived":
            raise ValueError("form='printed' is available with backend='python' only")
        status, T, X, U, XR, E, t_stop = run_firmware(
            s.plant, s.name, s.ref_name, x0, *(a for a, _ in s.arrays(values)), dt, n, hold,
            u_max, backend=backend, sensor=sensor, observer_bandwidth=observer_bandwidth)
        metrics = _metrics(X, U, XR, E)
    elif backend == "c":
        if form != "derived":
            raise ValueError("form='printed' is available with backend='python' only")
        status, m, (T, X, U, XR, E) = _call_c(s, x0, values, dt, n, hold,
                                              math.inf if u_max is None else u_max)
        t_stop = m[4]
        metrics = {"final_error": m[0], "rms_error": m[1], "max_abs_u": m[2],
                   "energy": float(E[-1]) if len(T) else 0.0}
    else:
        status, T, X, U, XR, E, t_stop = simulate_python(
            s.name, s.ref_name, np.array(x0), *(a for a, _ in s.arrays(values)), dt, n, hold,
            u_max, form,
            plant=s.plant)
        metrics = _metrics(X, U, XR, E)
    if status == 0:
        t_stop = n * dt
    return SimulationResult(T, X, U, XR, E, s.reasons[status][0], status, float(t_stop),
                            metrics, s.name, s.ref_name, s.plant.name)
