"""Baseline: LQR on the Jacobian linearisation of plant (1) about the reference.

u = u*(t) - K (x - x*(t)), with the reference state x*(t) = F^-1(y*, y*', y*'') (the
flat inverse, current branch x3 >= 0) and the reference input from the flat
parametrisation, u*(t) = (y*''' - h(x*)) / p(x*).  The gain K = (k_x1, k_x2, k_x3) is a
runtime gain vector; its defaults are the LQR gain R^-1 B^T P of the Jacobian (A, B)
at the equilibrium x1 = 0.4 rad (P from ``scipy.linalg.solve_continuous_are``), see
:func:`lqr_gains`.

Matched bandwidth (docs/CONTROLLERS.md): the Jacobian of the beam balance at 0.4 rad
has the open-loop poles +-4.585j (the beam oscillates about the magnetic equilibrium)
and -R/L = -16.65; every LQR closed loop has poles of magnitude >= 4.58 (the stable
mirror images of the open-loop poles as Q -> 0, then further out), so the pole
*magnitude* of the nested controller's (s + 1)^3 cannot be matched.  We match the
dominant decay rate instead: Q = diag(q1, 0, 0), R = 1 with q1 chosen
(:func:`matched_weight`) so that the slowest closed-loop pole has real part -omega = -1,
the decay rate of (s + 1)^3.

The law is generic (flat inverse, h, p of any declared plant); only the default gains
are a design on one plant.  On the levitated ball (Jacobian at the nominal 6 mm gap:
open-loop poles +-57.18 and -R/L = -26.67) no LQR of this family decays as slowly as
the nested controller's omega = 20: the cheapest one (q1 -> 0) mirrors the unstable
pole and leaves the coil's -26.67, and larger q1 only move the poles out
(:func:`matched_weight` raises).  The ball's defaults (``plants/levitated_ball.py``,
``gain_defaults["lqr"]``) are the design with q1 = :data:`Q1_BALL`, R = 1, whose poles
(-57.19, -57.17, -26.67) are within 0.02 % of that limit: the slowest-decaying LQR,
1.33 times faster than the matched rate.

The certificate is dx = x - x*(t) and dx' along the *true* closed loop; the LQR
cost-to-go V = dx^T P dx and V' = 2 dx^T P dx' are formed from them with the P of the
same Riccati solution (:func:`lqr_solution`), see tests/test_baselines.py.  The input
gain reported for the low-gain check is p(x), as for every controller of the API.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from ..plants import default_plant, get_plant
from ..spec.vectors import Field, Vector
from ..symbolic.flatness import derive
from .base import REF, ControlLaw, Controller
from .nested import CONTROLLER as NESTED

#: the weights of the beam-balance defaults: Q = diag(Q1_MATCHED, 0, 0) [1/rad^2],
#: R = R_MATCHED [1/V^2]; Q1_MATCHED = matched_weight() (checked by the tests)
Q1_MATCHED = 606.6813422779809
R_MATCHED = 1.0
#: the weight of the levitated ball's defaults, Q = diag(Q1_BALL, 0, 0) [1/m^2], R = 1
Q1_BALL = 1.0

GAINS = Vector("lqr", "gains", "LQR state-feedback gains (k_x1, k_x2, k_x3)", [
    Field("k_x1", -0.9457417797316497, "V/rad", "Gain on the angle error x1 - x1*"),
    Field("k_x2", 5.36863747666309, "V s/rad", "Gain on the velocity error x2 - x2*"),
    Field("k_x3", 0.5430115135946934, "V/A", "Gain on the current error x3 - x3*"),
])
kx = GAINS.symbols


# ---------------------------------------------------------------- numeric design
def _plant(plant):
    return default_plant() if plant is None else get_plant(plant)


def operating_point(plant=None) -> float:
    """The Jacobian's operating point: the plant's declared nominal flat output (x1).

    Beam balance 0.4 rad (the sine's centre), levitated ball 6 mm (its nominal gap).
    """
    return float(_plant(plant).state[0].default)


def matched_omega(plant=None) -> float:
    """The bandwidth the defaults are matched to: the nested controller's omega on ``plant``
    (beam balance 1, the paper's; levitated ball 20)."""
    return float(NESTED.gains_for(_plant(plant)).omega)


def jacobian(point: float | None = None, params=None, plant=None):
    """(A, B) of ``plant`` linearised at rest at the flat output ``point``.

    Parameters
    ----------
    point : float, optional
        Equilibrium value of x1 (x2 = 0, x3 the equilibrium current); default
        :func:`operating_point`.
    params : sequence of float, optional
        Plant parameters in C order (default: the plant's declared ones).
    plant : Plant or str, optional
        The plant (default: the beam balance).

    Returns
    -------
    A : ndarray, shape (3, 3)
    B : ndarray, shape (3, 1)
    """
    pl = _plant(plant)
    point = operating_point(pl) if point is None else float(point)
    A_s, B_s, ieq = _symbolic_jacobian(pl)
    vals = pl.params.defaults if params is None else np.asarray(params, dtype=float)
    sub = dict(zip(pl.params.symbols, map(float, vals)))
    sub[_POINT] = point
    i_eq = float(ieq.subs(sub))
    X = pl.state_symbols
    sub.update({X[0]: point, X[1]: 0.0, X[2]: i_eq})
    A = np.array(A_s.subs(sub).evalf(), dtype=float)
    B = np.array(B_s.subs(sub).evalf(), dtype=float)
    return A, B


_POINT = sp.Symbol("y_eq", positive=True)


@cache
def _symbolic_jacobian(plant):
    f = plant.vector_field()
    ieq, _ = derive(plant).equilibrium(_POINT)
    return f.jacobian(plant.state_symbols), f.diff(plant.u), ieq


def _weights(q, r):
    Q = np.asarray(q, dtype=float)
    Q = np.diag(Q) if Q.ndim == 1 else (np.diag([float(Q), 0.0, 0.0]) if Q.ndim == 0 else Q)
    R = np.atleast_2d(np.asarray(r, dtype=float))
    return Q, R


def lqr_solution(q, r, point: float | None = None, params=None, plant=None):
    """K and P of the LQR on the Jacobian at ``point``.

    Parameters
    ----------
    q : float, sequence of 3 floats or (3, 3) array
        State weight: a scalar is Q = diag(q, 0, 0) (flat output only), a sequence the
        diagonal.
    r : float
        Input weight R, 1/V^2.
    point, params, plant
        As for :func:`jacobian`.

    Returns
    -------
    K : ndarray, shape (3,)
        R^-1 B^T P.
    P : ndarray, shape (3, 3)
        Stabilising solution of A^T P + P A - P B R^-1 B^T P + Q = 0.
    """
    import scipy.linalg

    A, B = jacobian(point, params, plant)
    Q, R = _weights(q, r)
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ P).reshape(-1)
    return K, P


def lqr_gains(q, r, point: float | None = None, params=None,
              plant=None) -> tuple[float, float, float]:
    """The LQR gain (k_x1, k_x2, k_x3) for weights ``q``, ``r`` (see :func:`lqr_solution`)."""
    K, _ = lqr_solution(q, r, point, params, plant)
    return tuple(float(k) for k in K)


def closed_loop_poles(gains, point: float | None = None, params=None, plant=None) -> np.ndarray:
    """Eigenvalues of A - B K of the Jacobian at ``point``."""
    A, B = jacobian(point, params, plant)
    return np.linalg.eigvals(A - B @ np.asarray(gains, dtype=float).reshape(1, -1))


def slowest_decay(q1: float, r: float = R_MATCHED, plant=None) -> float:
    """min(-Re s) over the closed-loop poles of the LQR with Q = diag(q1, 0, 0)."""
    return float(np.min(-closed_loop_poles(lqr_gains(q1, r, plant=plant), plant=plant).real))


def matched_weight(omega: float | None = None, r: float = R_MATCHED, plant=None) -> float:
    """The weight q1 (Q = diag(q1, 0, 0)) whose LQR has slowest decay rate ``omega``.

    The slowest decay rate grows monotonically with q1 from its q1 -> 0 limit (the
    stable mirror images of the open-loop poles); it is found by Brent's method on
    log10 q1 in [-6, 12].  ValueError if ``omega`` is below that limit (no LQR of this
    family is that slow: the levitated ball, see the module docstring).
    """
    import scipy.optimize

    omega = matched_omega(plant) if omega is None else float(omega)

    def excess(lq):
        return slowest_decay(10.0**lq, r, plant) - omega

    if excess(-6.0) > 0:
        raise ValueError(f"no LQR with Q = diag(q1, 0, 0), R = {r} decays as slowly as "
                         f"omega = {omega}: the slowest rate is >= {excess(-6.0) + omega:.4g}")
    return float(10.0 ** scipy.optimize.brentq(excess, -6.0, 12.0, xtol=1e-14))


# ---------------------------------------------------------------- symbolic law
def reference_state(derivation) -> sp.Matrix:
    """x*(t) = F^-1(y*, y*', y*''): the flat inverse at the reference (branch x3 >= 0)."""
    n = derivation.plant.n
    return derivation.flat_inverse(1).subs(dict(zip(derivation.FLAT, REF[:n, 0])),
                                           simultaneous=True)


def law(derivation, h, p) -> ControlLaw:
    n = derivation.plant.n
    X = sp.Matrix(derivation.plant.state_symbols)
    xs = reference_state(derivation)
    at_ref = dict(zip(X, xs))
    u_ref = (REF[n] - h.subs(at_ref, simultaneous=True)) / p.subs(at_ref, simultaneous=True)
    dx = X - xs
    u = u_ref - sum((k * d for k, d in zip(kx, dx)), sp.S.Zero)
    return ControlLaw(u=u, p=p, parts={"x_ref": xs, "u_ref": u_ref, "dx": dx})


CERTIFICATE_OUTPUTS = ("dx1", "dx2", "dx3", "dx1_dot", "dx2_dot", "dx3_dot")


def deviation(derivation, control: ControlLaw) -> dict:
    """dx = x - x*(t) and dx' = f(x, u) - x*'(t) along the true closed loop."""
    n = derivation.plant.n
    xs, dx = control.parts["x_ref"], control.parts["dx"]
    xs_dot = xs.jacobian(REF[:n, 0]) * REF[1:n + 1, 0]
    f = derivation.plant.vector_field().subs(derivation.plant.u, control.u)
    dxdot = f - xs_dot
    out = {f"dx{i + 1}": dx[i] for i in range(n)}
    out.update({f"dx{i + 1}_dot": dxdot[i] for i in range(n)})
    return out


CONTROLLER = Controller(
    name="lqr", order=3, title="LQR on the Jacobian linearisation about the reference (baseline)",
    gains=GAINS, gains_class="LQRGains", law=law, certificate=deviation,
    certificate_suffix="deviation",
    certificate_doc="dx = x - x*(t) and dx' along the closed loop (V = dx^T P dx: see lqr.py).",
    doc="LQR about the reference, u = u*(t) - K (x - x*(t)): voltage u.", module=__name__)
