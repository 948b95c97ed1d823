"""The simulation API: :func:`simulate` runs a closed loop on the generated C
(or on the Python reference simulator) and returns a :class:`SimulationResult`.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field

import numpy as np

from .parameters import BezierReference, NestedGains, PlantParams, SineReference, SlidingGains

__all__ = ["simulate", "SimulationResult", "STOP_REASONS"]

#: stop reason code -> (name, explanation)
STOP_REASONS = {
    0: ("completed", "the run reached t_final"),
    1: ("nonfinite", "a state or input became NaN/inf"),
    2: ("invalid_parameter", "invalid parameter or gain"),
    3: ("zero_air_gap", "|sin x1| < 1e-6: the beam reached the magnet (x1 = 0 or pi)"),
    4: ("zero_current", "|p| < 1e-6: the current is ~0, the input has no effect on the jerk"),
    5: ("no_real_current", "F3 + alpha2 cos F1 < 0"),
    6: ("overflow", "finite inputs gave a non-finite result"),
    7: ("null_pointer", "a NULL pointer was passed"),
    8: ("blowup", "|x2|, |x3| or |u| exceeded 1e6"),
    9: ("bad_argument", "invalid simulator argument"),
}
_CTRL = {"nested": 0, "sliding": 1}
_REF = {"bezier": 0, "sine": 1}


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

    @property
    def completed(self) -> bool:
        return self.status_code == 0

    @property
    def reason(self) -> str:
        return STOP_REASONS[self.status_code][1]


def _steps(t_final, dt):
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite positive number, got {dt!r}")
    if not (isinstance(t_final, (int, float)) and math.isfinite(t_final) and t_final >= 0):
        raise ValueError(f"t_final must be a finite number >= 0, got {t_final!r}")
    n = int(round(t_final / dt))
    if abs(n * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ValueError(f"t_final = {t_final} is not a multiple of dt = {dt}")
    return n


def _hold(sample_period, dt):
    if sample_period is None:
        return 0
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise ValueError(f"sample_period must be > 0, got {sample_period!r}")
    k = int(round(sample_period / dt))
    if k < 1 or abs(k * dt - sample_period) > 1e-9 * sample_period:
        raise ValueError(f"sample_period = {sample_period} must be a multiple of dt = {dt}")
    return k


def resolve_inputs(controller, reference, x0, params, gains, omega, reference_params,
                   controller_params):
    """Validate names and fill defaults; return the runtime vectors."""
    if controller not in _CTRL:
        raise ValueError(f"controller must be one of {sorted(_CTRL)}, got {controller!r}")
    if reference not in _REF:
        raise ValueError(f"reference must be one of {sorted(_REF)}, got {reference!r}")
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.size != 3 or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be 3 finite numbers (x1 rad, x2 rad/s, x3 A), got {x0}")
    params = params or PlantParams()
    if not isinstance(params, PlantParams):
        raise ValueError("params must be a PlantParams")
    controller_params = controller_params or params
    if controller == "nested":
        gains = gains or NestedGains()
        if not isinstance(gains, NestedGains):
            raise ValueError("gains for the nested controller must be NestedGains")
        if omega is not None:
            gains = NestedGains(gains.K, gains.alpha, gains.beta, float(omega))
    else:
        gains = gains or SlidingGains()
        if not isinstance(gains, SlidingGains):
            raise ValueError("gains for the sliding controller must be SlidingGains")
        if omega not in (None, 1, 1.0):
            raise ValueError("omega applies to the nested controller only")
    refobj = reference_params or (BezierReference() if reference == "bezier" else SineReference())
    expected = BezierReference if reference == "bezier" else SineReference
    if not isinstance(refobj, expected):
        raise ValueError(f"reference_params for {reference!r} must be {expected.__name__}")
    return x0, params, controller_params, gains, refobj


def simulate(controller: str = "nested", reference: str = "bezier", x0=(-0.1, 0.0, 0.5),
             t_final: float = 10.0, dt: float = 1e-3, backend: str = "c",
             params: PlantParams | None = None, gains=None, sample_period: float | None = None,
             u_max: float | None = None, *, omega: float | None = None,
             reference_params=None, controller_params: PlantParams | None = None,
             form: str = "derived") -> SimulationResult:
    """Simulate the closed loop with fixed-step RK4.

    Parameters
    ----------
    controller : {"nested", "sliding"}
    reference : {"bezier", "sine"}
    x0 : 3 floats
        Initial state (x1 rad, x2 rad/s, x3 A).
    t_final, dt : float
        Horizon and RK4 step, s (t_final a multiple of dt).
    backend : {"c", "python"}
        The generated C library, or the Python reference simulator.
    params : PlantParams, optional
        Plant parameters (paper's by default).
    gains : NestedGains or SlidingGains, optional
        Controller gains (paper's by default).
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

    Returns
    -------
    SimulationResult
    """
    x0, params, cparams, gains, refobj = resolve_inputs(
        controller, reference, x0, params, gains, omega, reference_params, controller_params)
    n = _steps(t_final, dt)
    hold = _hold(sample_period, dt)
    if u_max is not None and not (math.isfinite(u_max) and u_max > 0):
        raise ValueError(f"u_max must be a finite positive voltage, got {u_max!r}")
    if backend == "c":
        if form != "derived":
            raise ValueError("form='printed' is available with backend='python' only")
        status, T, X, U, XR, E, t_stop = _simulate_c(
            controller, reference, x0, params, cparams, gains, refobj, dt, n, hold, u_max)
    elif backend == "python":
        from .pysim import simulate_python

        status, T, X, U, XR, E, t_stop = simulate_python(
            controller, reference, x0, params.as_array(), cparams.as_array(), gains.as_array(),
            refobj.as_array(), dt, n, hold, u_max, form)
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
    return SimulationResult(T, X, U, XR, E, STOP_REASONS[status][0], status, float(t_stop),
                            metrics, controller, reference)


def _simulate_c(controller, reference, x0, params, cparams, gains, refobj, dt, n, hold, u_max):
    from .bindings import _dptr, _p, load_library

    lib = load_library().raw
    rows = n + 1
    T, X, U, XR, E = (np.zeros(rows), np.zeros((rows, 3)), np.zeros(rows), np.zeros(rows),
                      np.zeros(rows))
    metrics = np.zeros(5)
    n_rows = ctypes.c_long(0)
    vec = [np.ascontiguousarray(a, dtype=float) for a in (
        x0, params.as_array(), cparams.as_array(), gains.as_array(), refobj.as_array())]
    status = lib.maglev_simulate(_CTRL[controller], _REF[reference], *map(_p, vec), dt, n, hold,
                                 float(u_max) if u_max is not None else 0.0,
                                 *map(_p, (T, X, U, XR, E)), ctypes.byref(n_rows),
                                 metrics.ctypes.data_as(_dptr))
    k = n_rows.value
    return status, T[:k], X[:k], U[:k], XR[:k], E[:k], metrics[4]
