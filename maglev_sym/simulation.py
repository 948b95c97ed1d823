"""The simulation API: :func:`simulate` runs a closed loop on the generated C
(or on the Python reference simulator) and returns a :class:`SimulationResult`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache, lru_cache

import numpy as np

from .controllers import controller_id, get_controller
from .parameters import PlantParams, plant_params_class
from .plants import Plant, default_plant, get_plant
from .references import get_reference, reference_id
from .spec.status import stop_reasons

__all__ = ["simulate", "SimulationResult", "STOP_REASONS", "resolve_inputs", "n_steps_of",
           "hold_of", "stop_reasons_of"]


def stop_reasons_of(plant: Plant | str | None = None) -> dict[int, tuple[str, str]]:
    """Stop reason code -> (name, explanation) for ``plant`` (from the status table)."""
    return _stop_reasons(get_plant(plant).name)


@cache
def _stop_reasons(plant_name: str) -> dict[int, tuple[str, str]]:
    return stop_reasons(get_plant(plant_name).status_text_fields())


@cache
def _default(cls, *args):
    """The default instance of a (frozen) parameter dataclass, built once."""
    return cls(*args)


@cache
def _default_gains(plant, ctrl):
    return plant.default_gains(ctrl)


@lru_cache(maxsize=1024)
def _array(value) -> tuple[np.ndarray, int]:
    """``value.as_array()`` of a frozen parameter dataclass (read-only) and its address,
    cached (a ``PlantParams`` is immutable, so its array is too)."""
    a = value.as_array()
    a.flags.writeable = False
    return a, a.ctypes.data


#: the loaded library of each plant (memoised per process: a regenerated generated/
#: is picked up by a new process, or by ``maglev_sym.bindings.load_library``)
_LIBRARIES: dict = {}


def _library(plant):
    lib = _LIBRARIES.get(plant.name)
    if lib is None:
        from .bindings import load_library

        lib = _LIBRARIES[plant.name] = load_library(plant=plant)
    return lib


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
        """This result as a pandas.DataFrame (see :func:`maglev_sym.interop.to_pandas`)."""
        from .interop import to_pandas

        return to_pandas(self)

    def to_xarray(self):
        """This result as an xarray.Dataset (see :func:`maglev_sym.interop.to_xarray`)."""
        from .interop import to_xarray

        return to_xarray(self)


def n_steps_of(t_final, dt) -> int:
    """Number of RK4 steps of a run; ValueError unless t_final is a multiple of dt."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite positive number, got {dt!r}")
    if not (isinstance(t_final, (int, float)) and math.isfinite(t_final) and t_final >= 0):
        raise ValueError(f"t_final must be a finite number >= 0, got {t_final!r}")
    n = int(round(t_final / dt))
    if abs(n * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ValueError(f"t_final = {t_final} is not a multiple of dt = {dt}")
    return n


def hold_of(sample_period, dt) -> int:
    """Zero-order-hold period in steps (0: continuous-time control)."""
    if sample_period is None:
        return 0
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise ValueError(f"sample_period must be > 0, got {sample_period!r}")
    k = int(round(sample_period / dt))
    if k < 1 or abs(k * dt - sample_period) > 1e-9 * sample_period:
        raise ValueError(f"sample_period = {sample_period} must be a multiple of dt = {dt}")
    return k


def resolve_inputs(controller, reference, x0, params, gains, omega, reference_params,
                   controller_params, plant=None):
    """Validate names and fill defaults; return ``(x0, params, controller_params, gains, ref)``.

    ``controller`` and ``reference`` are registry names; the parameter objects default to
    the plant's (the paper's for the beam balance).
    """
    plant = get_plant(plant)
    ctrl = get_controller(controller)
    ref = get_reference(reference)
    x0 = np.asarray(plant.default_initial_state() if x0 is None else x0, dtype=float).reshape(-1)
    if x0.size != plant.n or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be {plant.n} finite numbers ("
                         + ", ".join(f"{f.name} {f.unit}" for f in plant.state) + f"), got {x0}")
    pcls = PlantParams if plant is default_plant() else plant_params_class(plant)
    params = _default(pcls) if params is None else params
    if not isinstance(params, pcls):
        raise ValueError(f"params must be a {pcls.__name__}")
    controller_params = params if controller_params is None else controller_params
    if not isinstance(controller_params, pcls):
        raise ValueError(f"controller_params must be a {pcls.__name__}")
    gcls = ctrl.gains_dataclass
    gains = _default_gains(plant, ctrl) if gains is None else gains
    if not isinstance(gains, gcls):
        raise ValueError(f"gains for the {ctrl.name} controller must be {gcls.__name__}")
    if omega is not None:
        if "omega" not in ctrl.gains.names:
            if omega not in (1, 1.0):
                raise ValueError(f"omega applies to controllers with an omega gain, not "
                                 f"{ctrl.name!r}")
        else:
            gains = gains.replace(omega=float(omega))
    rcls = ref.dataclass
    if reference_params is None:
        reference_params = _default(rcls, *plant.default_reference(ref))
    if not isinstance(reference_params, rcls):
        raise ValueError(f"reference_params for {ref.name!r} must be {rcls.__name__}")
    return x0, params, controller_params, gains, reference_params


def simulate(controller: str = "nested", reference: str = "bezier", x0=None,
             t_final: float = 10.0, dt: float = 1e-3, backend: str = "c",
             params: PlantParams | None = None, gains=None, sample_period: float | None = None,
             u_max: float | None = None, *, omega: float | None = None,
             reference_params=None, controller_params: PlantParams | None = None,
             form: str = "derived", plant: str | Plant | None = None) -> SimulationResult:
    """Simulate the closed loop with fixed-step RK4.

    Parameters
    ----------
    controller : str
        A registered controller (``maglev_sym.controllers.controllers()``: ``"nested"``,
        ``"sliding"``, ...).
    reference : {"bezier", "sine"}
    x0 : sequence of float, optional
        Initial state (beam balance: x1 rad, x2 rad/s, x3 A); default: the plant's
        declared initial state (the paper's (-0.1, 0, 0.5) for the beam balance).
    t_final, dt : float
        Horizon and RK4 step, s (t_final a multiple of dt).
    backend : {"c", "python"}
        The generated C simulator, or the Python twin (lambdified from the same spec).
    params : PlantParams, optional
        Plant parameters (the plant's defaults, the paper's for the beam balance).
    gains : the controller's gain dataclass, optional
        Controller gains (its declared defaults: the paper's).
    sample_period : float, optional
        Zero-order-hold period (a multiple of dt); None = controller at every stage.
    u_max : float, optional
        Voltage limit |u| <= u_max; None = unlimited.
    omega : float, optional
        Bandwidth of the time-scaled nested controller (overrides ``gains.omega``).
    reference_params : BezierReference or SineReference, optional
    controller_params : PlantParams, optional
        Parameters the controller uses (default: ``params``, i.e. no model error).
    form : {"derived", "printed"}
        Python backend only: the paper's printed h, p instead of the derived ones.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).

    Returns
    -------
    SimulationResult
    """
    plant = get_plant(plant)
    x0, params, cparams, gains, refobj = resolve_inputs(
        controller, reference, x0, params, gains, omega, reference_params, controller_params,
        plant)
    name = get_controller(controller).name
    n = n_steps_of(t_final, dt)
    hold = hold_of(sample_period, dt)
    if u_max is not None and not (math.isfinite(u_max) and u_max > 0):
        raise ValueError(f"u_max must be a finite positive voltage, got {u_max!r}")
    x0 = np.ascontiguousarray(x0)
    arrays = [_array(v) for v in (params, cparams, gains, refobj)]
    vectors = (x0, *(a for a, _ in arrays))
    if backend == "c":
        if form != "derived":
            raise ValueError("form='printed' is available with backend='python' only")
        lib = _library(plant)
        status, run = lib.simulate_addresses(
            controller_id(name), reference_id(reference),
            [x0.ctypes.data, *(addr for _, addr in arrays)], float(dt), n, hold,
            float(u_max) if u_max is not None else math.inf)
        k = run.n_rows.value
        T, X, U, XR, E, t_stop = (run.t[:k], run.x[:k], run.u[:k], run.xref[:k],
                                  run.energy[:k], run.metrics[4])
    elif backend == "python":
        from .pysim import simulate_python

        status, T, X, U, XR, E, t_stop = simulate_python(
            name, reference, *vectors, dt, n, hold, u_max, form, plant=plant)
    else:
        raise ValueError(f"backend must be 'c' or 'python', got {backend!r}")
    if status == 0:
        t_stop = n * dt
    e = X[:, 0] - XR if len(T) else np.zeros(0)
    metrics = {
        "final_error": float(abs(e[-1])) if len(e) else math.nan,
        "rms_error": float(np.sqrt(np.mean(e**2))) if len(e) else math.nan,
        "max_abs_u": float(np.max(np.abs(U))) if len(U) else math.nan,
        "energy": float(E[-1]) if len(E) else 0.0,
    }
    return SimulationResult(T, X, U, XR, E, stop_reasons_of(plant)[status][0], status,
                            float(t_stop), metrics, name, reference, plant.name)
