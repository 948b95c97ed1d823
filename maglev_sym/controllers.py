"""Controllers of the paper, derived symbolically in the state x.

* nested saturation: linearizing input (8) + feedforward (10) + coordinates (13)
  + control (16) with the saturation (15), optionally time-scaled by a
  bandwidth omega (omega = 1 is the paper's controller);
* sliding mode (33), the paper's comparison controller;
* the Lyapunov functions V1, V2, V3 (17)-(24) and V (30) and their time
  derivatives along the *true* closed loop (plant (1) with the controller), so that
  checking their sign checks the whole chain, not only the ideal integrator chain.

By default h and p are the derived state forms h(x), p(x), which are correct for
either sign of the current.  ``form="printed"`` uses the paper's printed flat-form
h and p of (7) instead (for comparison only; see docs/ERRATA.md).
"""

from __future__ import annotations

import sympy as sp

from . import flatness
from .model import STATE, u, vector_field

__all__ = [
    "REF", "NESTED_GAIN_SYMBOLS", "SLIDING_GAIN_SYMBOLS", "T_MATRIX",
    "sat", "tracking_errors", "nested_saturation", "sliding_mode", "lyapunov_nested",
    "sliding_surface", "closed_loop_flat_derivative",
]

#: reference derivatives (x1*, x1*', x1*'', x1*''')
REF = sp.Matrix(sp.symbols("r0 r1 r2 r3", real=True))
K, alpha, beta, omega = sp.symbols("K alpha beta omega", positive=True)
NESTED_GAIN_SYMBOLS = (K, alpha, beta, omega)
W, lam1, lam2 = sp.symbols("W lambda1 lambda2", positive=True)
SLIDING_GAIN_SYMBOLS = (W, lam1, lam2)

#: the linear change of coordinates (13), q = T e
T_MATRIX = sp.Matrix([[1, 2, 1], [0, 1, 1], [0, 0, 1]])


def sat(s: sp.Expr, level: sp.Expr) -> sp.Expr:
    """Linear saturation sigma_m(s) of (15): s clipped to [-level, level]."""
    return sp.Min(sp.Max(s, -level), level)


def _h_p(form: str) -> tuple[sp.Expr, sp.Expr]:
    if form == "derived":
        return flatness.h_state(), flatness.p_state()
    if form == "printed":
        from . import paper

        F = flatness.flat_map()
        sub = {flatness.F1s: F[0], flatness.F2s: F[1], flatness.F3s: F[2]}
        return paper.eq7_h().subs(sub), paper.eq7_p().subs(sub)
    raise ValueError(f"form must be 'derived' or 'printed', got {form!r}")


def tracking_errors() -> sp.Matrix:
    """Flat output errors e = F(x) - (x1*, x1*', x1*'')."""
    return flatness.flat_map() - REF[:3, 0]


def scaled_coordinates(e: sp.Matrix | None = None) -> sp.Matrix:
    """q~ = T diag(1, 1/omega, 1/omega^2) e: (13) applied to the time-scaled errors."""
    e = tracking_errors() if e is None else e
    D = sp.diag(1, 1 / omega, 1 / omega**2)
    return T_MATRIX * D * e


def nested_virtual_input(q: sp.Matrix) -> sp.Expr:
    """v = omega^3 * (-q3 - K sigma_alpha((q2 + sigma_beta(q1)) / K)), eq. (16) scaled."""
    v_scaled = -q[2] - K * sat((q[1] + sat(q[0], beta)) / K, alpha)
    return omega**3 * v_scaled


def nested_saturation(form: str = "derived") -> dict[str, sp.Expr]:
    """Nested-saturation tracking controller.

    Returns
    -------
    dict
        ``u`` (coil voltage), ``v`` (correction of (10)), ``q`` (3x1, scaled
        coordinates), ``h``, ``p``.
    """
    h, p = _h_p(form)
    q = scaled_coordinates()
    v = nested_virtual_input(q)
    v_bar = REF[3] + v  # feedforward (10)
    return {"u": (v_bar - h) / p, "v": v, "q": q, "h": h, "p": p}


def sliding_mode(form: str = "derived") -> dict[str, sp.Expr]:
    """Sliding-mode controller (33): u = (v_sm - h)/p.

    v_sm = x1*''' - lambda2 e3 - lambda1 e2 - W sign(sigma),
    sigma = e3 + lambda2 e2 + lambda1 e1.
    """
    h, p = _h_p(form)
    e = tracking_errors()
    sigma = e[2] + lam2 * e[1] + lam1 * e[0]
    v_sm = REF[3] - lam2 * e[2] - lam1 * e[1] - W * sp.sign(sigma)
    return {"u": (v_sm - h) / p, "sigma": sigma, "h": h, "p": p}


def closed_loop_flat_derivative(u_expr: sp.Expr) -> sp.Matrix:
    """dF/dt along plant (1) with input ``u_expr``: J_F(x) f(x, u), not simplified.

    Kept unsimplified on purpose: evaluated numerically it goes through the plant
    and the controller, so it checks that the linearization really cancels h.
    """
    F = flatness.flat_map()
    return F.jacobian(STATE) * vector_field().subs(u, u_expr)


def lyapunov_nested(form: str = "derived") -> dict[str, sp.Expr]:
    """Lyapunov functions of Section 3 and their derivatives along the closed loop.

    V1 = q1^2/2, V2 = q2^2/2, V3 = q3^2/2 (17)-(24), V = q^T q / 2 (30), in the
    scaled coordinates q~ (= q for omega = 1); derivatives are with respect to
    real time t, through plant (1) and the controller.
    """
    ctrl = nested_saturation(form)
    q = ctrl["q"]
    Fdot = closed_loop_flat_derivative(ctrl["u"])
    edot = Fdot - REF[1:4, 0]
    qdot = scaled_coordinates(edot)
    V1, V2, V3 = q[0] ** 2 / 2, q[1] ** 2 / 2, q[2] ** 2 / 2
    return {
        "q1": q[0], "q2": q[1], "q3": q[2],
        "V1": V1, "V2": V2, "V3": V3, "V": V1 + V2 + V3,
        "V1dot": q[0] * qdot[0], "V2dot": q[1] * qdot[1], "V3dot": q[2] * qdot[2],
        "Vdot": (q.T * qdot)[0, 0],
    }


def sliding_surface(form: str = "derived") -> dict[str, sp.Expr]:
    """sigma of (33) and its time derivative along the closed loop."""
    ctrl = sliding_mode(form)
    Fdot = closed_loop_flat_derivative(ctrl["u"])
    edot = Fdot - REF[1:4, 0]
    return {"sigma": ctrl["sigma"], "sigma_dot": edot[2] + lam2 * edot[1] + lam1 * edot[0]}
