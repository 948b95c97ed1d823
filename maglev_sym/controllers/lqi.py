"""Baseline: LQI, the LQR on the Jacobian augmented with the integral of e1, with the
flat feedforward.

u = u*(t) - K (x - x*(t)) - k_z z,   z' = e1 = x1 - x1*(t),

with the reference state x*(t) = F^-1(y*, y*', y*'') and input u*(t) = (y*''' -
h(x*)) / p(x*) from the flat parametrisation (as ``lqr``).  The gain (k_x1, k_x2, k_x3,
k_z) is a runtime gain vector; its defaults are the LQR gain R^-1 B_a^T P of the
augmented Jacobian

    A_a = [[A, 0], [C, 0]],   B_a = [B; 0],   C = (1, 0, 0)

at the plant's nominal point (:func:`lqr.jacobian`, beam balance 0.4 rad, levitated ball
6 mm), P from ``scipy.linalg.solve_continuous_are`` (:func:`lqi_solution`), with
Bryson's weights Q = diag(1 / dx_max^2, 1 / z_max^2), R = 1 / u_max^2 for stated
maxima (:func:`bryson_weights`; :data:`BRYSON_BEAM`, :data:`BRYSON_BALL`, the ball's
gains in ``plants/levitated_ball.py``, ``gain_defaults["lqi"]``).  The integral rejects
a constant model error, which a static LQR leaves as an offset.

Anti-windup with the voltage limit: conditional integration, z' = e1 while the law's
voltage is within |u| <= u_max and z' = 0 while it is clipped (as ``nested_integral``).

The certificate is the augmented deviation (dx, z) = (x - x*(t), z) and its derivative
along the *true*, unlimited closed loop (z' = e1), from which the cost-to-go
(dx, z)^T P (dx, z) is formed with the P of the same Riccati solution (:func:`lqi_solution`).
Design and measured results: docs/INTEGRAL_BASELINES.md.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..spec.vectors import Field, Vector
from .base import ControlLaw, Controller, ControllerState, tracking_errors
from .lqr import deviation, jacobian
from .lqr import law as lqr_law

#: Bryson's maxima of the beam-balance defaults: |x1 - x1*| [rad], |x2 - x2*| [rad/s],
#: |x3 - x3*| [A], |z| [rad s], |u| [V] (the amplifier's 30 V)
BRYSON_BEAM = {"dx1": 0.01, "dx2": 0.1, "dx3": 1.0, "z": 0.001, "u": 30.0}
#: Bryson's maxima of the levitated ball's defaults: [m], [m/s], [A], [m s], [V]
BRYSON_BALL = {"dx1": 1e-3, "dx2": 0.05, "dx3": 0.5, "z": 1e-4, "u": 30.0}

#: the beam-balance defaults: lqi_gains(BRYSON_BEAM) (checked by the tests); closed-loop
#: poles of the augmented Jacobian -110.8, -13.90, -9.194 +- 6.641j
GAINS = Vector("lqi", "gains", "LQI gains (k_x1, k_x2, k_x3, k_z)", [
    Field("k_x1", 6261.730602150467, "V/[y]", "Gain on the flat-output error x1 - x1*"),
    Field("k_x2", 596.6751459725265, "V s/[y]", "Gain on the velocity error x2 - x2*"),
    Field("k_x3", 34.18046296068945, "V/A", "Gain on the current error x3 - x3*"),
    Field("k_z", 29999.999999999516, "V/([y] s)",
          "Gain on the integral z of x1 - x1* (Bryson: u_max / z_max)"),
])
kx1, kx2, kx3, kz = GAINS.symbols

#: the integral of the tracking error e1 = x1 - x1* (rad s for the beam balance)
STATES = (ControllerState("z_lqi", "s*[y]", "integral of the tracking error e1"),)
Z = STATES[0].symbol


# ---------------------------------------------------------------- numeric design
def bryson_weights(maxima: dict) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's rule: Q = diag(1 / m_i^2) over (dx1, dx2, dx3, z), R = 1 / u_max^2.

    Parameters
    ----------
    maxima : dict
        The acceptable maxima ``dx1``, ``dx2``, ``dx3``, ``z`` and ``u`` (each > 0).

    Returns
    -------
    Q : ndarray, shape (4, 4)
    R : ndarray, shape (1, 1)

    Raises
    ------
    ValueError
        If a maximum is missing or not a finite number > 0.
    """
    names = ("dx1", "dx2", "dx3", "z", "u")
    vals = []
    for n in names:
        v = maxima.get(n) if isinstance(maxima, dict) else None
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v) \
                or v <= 0:
            raise ValueError(f"Bryson's maximum {n!r} must be a finite number > 0, got {v!r}")
        vals.append(float(v))
    m = np.array(vals)
    return np.diag(1.0 / m[:4] ** 2), np.array([[1.0 / m[4] ** 2]])


def augmented_jacobian(point: float | None = None, params=None, plant=None):
    """(A_a, B_a): the Jacobian of ``plant`` at rest at ``point`` (:func:`lqr.jacobian`)
    with the integral of x1 - x1* appended as the fourth state."""
    A, B = jacobian(point, params, plant)
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[n, 0] = 1.0
    return Aa, np.vstack([B, np.zeros((1, 1))])


def lqi_solution(maxima: dict, point: float | None = None, params=None, plant=None):
    """K_a and P of the LQR on the augmented Jacobian with Bryson's weights of ``maxima``.

    Returns
    -------
    K : ndarray, shape (4,)
        R^-1 B_a^T P = (k_x1, k_x2, k_x3, k_z).
    P : ndarray, shape (4, 4)
        Stabilising solution of A_a^T P + P A_a - P B_a R^-1 B_a^T P + Q = 0.
    """
    import scipy.linalg

    Aa, Ba = augmented_jacobian(point, params, plant)
    Q, R = bryson_weights(maxima)
    P = scipy.linalg.solve_continuous_are(Aa, Ba, Q, R)
    return np.linalg.solve(R, Ba.T @ P).reshape(-1), P


def lqi_gains(maxima: dict, point: float | None = None, params=None,
              plant=None) -> tuple[float, float, float, float]:
    """The LQI gain (k_x1, k_x2, k_x3, k_z) of :func:`lqi_solution`."""
    K, _ = lqi_solution(maxima, point, params, plant)
    return tuple(float(k) for k in K)


def closed_loop_poles(gains, point: float | None = None, params=None, plant=None) -> np.ndarray:
    """Eigenvalues of A_a - B_a K_a of the augmented Jacobian at ``point``."""
    Aa, Ba = augmented_jacobian(point, params, plant)
    return np.linalg.eigvals(Aa - Ba @ np.asarray(gains, dtype=float).reshape(1, -1))


# ---------------------------------------------------------------- symbolic law
def law(derivation, h, p) -> ControlLaw:
    if derivation.plant.n != 3:
        raise ValueError(f"lqi is designed for plants of order 3, not {derivation.plant.n}")
    static = lqr_law(derivation, h, p)  # u* - K dx with the lqr's gain symbols
    parts = static.parts
    u = parts["u_ref"] - kx1 * parts["dx"][0] - kx2 * parts["dx"][1] - kx3 * parts["dx"][2] \
        - kz * Z
    e = tracking_errors(derivation)
    return ControlLaw(u=u, p=p, parts={**parts, "e": e})


def dynamics(derivation, control: ControlLaw, u_applied, u_max) -> list:
    """z' = e1 while |u| <= u_max (the voltage is not clipped), else 0 (anti-windup)."""
    e1 = control.parts["e"][0]
    # unevaluated: Abs.eval would run signsimp on the whole law
    with sp.evaluate(False):
        return [sp.Piecewise((e1, sp.Abs(control.u) <= u_max), (0, True))]


CERTIFICATE_OUTPUTS = ("dx1", "dx2", "dx3", "z", "dx1_dot", "dx2_dot", "dx3_dot", "z_dot")


def augmented_deviation(derivation, control: ControlLaw) -> dict:
    """(dx, z) and (dx', z') along the true, unlimited closed loop (z' = e1)."""
    dev = deviation(derivation, control)
    out = {f"dx{i + 1}": dev[f"dx{i + 1}"] for i in range(3)}
    out["z"] = Z
    out.update({f"dx{i + 1}_dot": dev[f"dx{i + 1}_dot"] for i in range(3)})
    out["z_dot"] = control.parts["e"][0]
    return out


CONTROLLER = Controller(
    name="lqi", order=7,
    title="LQI: LQR with the integral of e1 on the Jacobian, flat feedforward (baseline)",
    gains=GAINS, gains_class="LQIGains", law=law, certificate=augmented_deviation,
    certificate_suffix="deviation",
    certificate_doc="(dx, z) and (dx', z') along the unlimited closed loop "
                    "(V = (dx, z)^T P (dx, z): see lqi.py).",
    doc="LQI about the reference, u = u*(t) - K (x - x*(t)) - k_z z: clipped voltage u and "
        "the integral's z'.",
    module=__name__, states=STATES, dynamics=dynamics)
