"""Nested saturation with integral action: the chain (z, e1, e2, e3), z' = e1.

The error chain e1' = e2, e2' = e3, e3' = v of the linearizing input (8) + (10) is
extended by the integral of the tracking error, z' = e1, so that (z, e1, e2, e3) is a
chain of four integrators driven by v; a model error (constant in the jerk channel) is
then rejected instead of leaving a steady error.  Teel's nested saturation for four
integrators, time-scaled by the bandwidth omega (docs/NESTED_INTEGRAL.md, checked by
tests/test_nested_integral_proof.py):

    zeta = (omega z, e1, e2 / omega, e3 / omega^2),   y = T4 zeta,
    T4 = [[1, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]],
    v = omega^3 (-y4 - K sat_alpha((y3 + sat_beta(y2 + sat_gamma(y1))) / K)),

with alpha K > 2 beta and beta > 2 gamma (each saturation level more than twice the
next inner one).  Unsaturated, v = -omega^4 z - 4 omega^3 e1 - 6 omega^2 e2 - 4 omega e3:
the four poles at -omega.

Anti-windup with the voltage limit: conditional integration, z' = e1 while the
controller's voltage is within |u| <= u_max and z' = 0 while it is clipped.  The
certificate is y, V_i = y_i^2 / 2, V = |y|^2 / 2 and their derivatives along the true,
unlimited closed loop (z' = e1).
"""

from __future__ import annotations

import sympy as sp

from ..spec.vectors import Constraint, Field, Vector
from .base import REF, ControlLaw, Controller, ControllerState, error_derivatives, sat, tracking_errors

#: the bandwidth of the defaults (rad/s) on the beam balance (docs/NESTED_INTEGRAL.md)
DEFAULT_OMEGA = 5.5

_pos = {"positive": True}
GAINS = Vector("nested_integral", "gains",
               "nested-saturation gains with integral action (K, alpha, beta, gamma, omega)", [
    Field("K", 1.0, "1", "Outer gain K", positive=True),
    Field("alpha", 3.0, "1", "Outer saturation level (of (y3 + sat_beta(.)) / K)", positive=True),
    Field("beta", 1.2, "1", "Middle saturation level (of y2 + sat_gamma(y1))", positive=True),
    Field("gamma", 0.5, "1", "Inner saturation level (of y1, the integral's coordinate)",
          positive=True),
    Field("omega", DEFAULT_OMEGA, "1/s", "Bandwidth: the four unsaturated poles at -omega",
          positive=True),
], constraints=[
    Constraint(sp.Symbol("alpha", **_pos) * sp.Symbol("K", **_pos) > 2 * sp.Symbol("beta", **_pos),
               "the outer saturation must switch off once |y3| <= beta (alpha*K > 2*beta)"),
    Constraint(sp.Symbol("beta", **_pos) > 2 * sp.Symbol("gamma", **_pos),
               "the middle saturation must switch off once |y2| <= gamma (beta > 2*gamma)"),
])
K, alpha, beta, gamma, omega = GAINS.symbols

#: the integral of the tracking error e1 = x1 - x1* (rad s for the beam balance)
STATES = (ControllerState("z1", "s*[y]", "integral of the tracking error e1"),)
Z = STATES[0].symbol

#: y = T4 zeta: the chain of four integrators in Teel's coordinates
T4 = sp.Matrix([[1, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]])


def scaled_chain(z: sp.Expr, e: sp.Matrix) -> sp.Matrix:
    """zeta = (omega z, e1, e2 / omega, e3 / omega^2): the chain in the time s = omega t."""
    return sp.Matrix([omega * z, e[0], e[1] / omega, e[2] / omega**2])


def coordinates(z: sp.Expr, e: sp.Matrix) -> sp.Matrix:
    """Teel's coordinates y = T4 zeta."""
    return T4 * scaled_chain(z, e)


def saturations(y: sp.Matrix) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """(s1, s2, s3) = (sat_gamma(y1), sat_beta(y2 + s1), K sat_alpha((y3 + s2) / K))."""
    s1 = sat(y[0], gamma)
    s2 = sat(y[1] + s1, beta)
    return s1, s2, K * sat((y[2] + s2) / K, alpha)


def virtual_input(y: sp.Matrix) -> sp.Expr:
    """v = omega^3 (-y4 - s3)."""
    return omega**3 * (-y[3] - saturations(y)[2])


def law(derivation, h, p) -> ControlLaw:
    if derivation.plant.n != 3:
        raise ValueError(f"nested_integral is designed for plants of order 3, not "
                         f"{derivation.plant.n}")
    e = tracking_errors(derivation)
    y = coordinates(Z, e)
    v = virtual_input(y)
    return ControlLaw(u=(REF[3] + v - h) / p, p=p, parts={"v": v, "y": y, "h": h, "e": e})


def dynamics(derivation, control: ControlLaw, u_applied, u_max) -> list:
    """z' = e1 while |u| <= u_max (the voltage is not clipped), else 0 (anti-windup)."""
    e1 = control.parts["e"][0]
    # unevaluated: Abs.eval would run signsimp on the whole law (minutes of codegen)
    with sp.evaluate(False):
        return [sp.Piecewise((e1, sp.Abs(control.u) <= u_max), (0, True))]


CERTIFICATE_OUTPUTS = ("y1", "y2", "y3", "y4", "V1", "V2", "V3", "V4", "V",
                       "V1dot", "V2dot", "V3dot", "V4dot", "Vdot")


def lyapunov(derivation, control: ControlLaw) -> dict:
    """y, V_i = y_i^2 / 2, V = |y|^2 / 2 and their real-time derivatives along the true,
    unlimited closed loop (plant with this input, z' = e1)."""
    y = control.parts["y"]
    e = control.parts["e"]
    ydot = coordinates(e[0], error_derivatives(derivation, control.u))
    out = {f"y{i + 1}": y[i] for i in range(4)}
    out.update({f"V{i + 1}": y[i] ** 2 / 2 for i in range(4)})
    out["V"] = (y.T * y)[0, 0] / 2
    out.update({f"V{i + 1}dot": y[i] * ydot[i] for i in range(4)})
    out["Vdot"] = (y.T * ydot)[0, 0]
    return out


CONTROLLER = Controller(
    name="nested_integral", order=5,
    title="nested saturation with integral action (four-integrator chain)",
    gains=GAINS, gains_class="NestedIntegralGains", law=law, certificate=lyapunov,
    certificate_suffix="lyapunov",
    certificate_doc="y, V1..V4, V and their derivatives along the unlimited closed loop.",
    doc="Nested saturation with integral action: clipped voltage u and the integrator's z'.",
    module=__name__, states=STATES, dynamics=dynamics)
