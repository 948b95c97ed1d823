"""Baseline: exact feedback linearisation with linear pole placement, no saturation.

u = (y*''' - k1 e1 - k2 e2 - k3 e3 - h) / p, so that the flat error chain becomes the
linear system e''' = -k1 e1 - k2 e2 - k3 e3, with characteristic polynomial
s^3 + k3 s^2 + k2 s + k1 (Hurwitz iff k1, k2, k3 > 0 and k2 k3 > k1).

Matched bandwidth (docs/CONTROLLERS.md): the paper's nested controller (16), unsaturated,
is v = omega^3 (-q1 - q2 - q3) = -omega^3 e1 - 3 omega^2 e2 - 3 omega e3, i.e. the
closed loop (s + omega)^3.  The defaults k = (omega^3, 3 omega^2, 3 omega) with
omega = 1 give this controller exactly the same linear closed loop: the two differ only
in the saturations.

The certificate is the quadratic Lyapunov function V = e^T P(k) e of the linear error
chain, with P(k) the symbolic solution of A(k)^T P + P A(k) = -I (A(k) the companion
matrix of the gains), and its time derivative along the *true* closed loop (plant with
this input); on the exact closed loop V' = -e^T e.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..spec.vectors import Constraint, Field, Vector
from .base import REF, ControlLaw, Controller, error_derivatives, tracking_errors

#: the bandwidth the defaults are matched to: the paper's nested controller, omega = 1
MATCHED_OMEGA = 1.0

GAINS = Vector("linearizing", "gains", "pole-placement gains (k1, k2, k3)", [
    Field("k1", MATCHED_OMEGA**3, "1/s^3", "Gain on e1 (default omega^3: (s + omega)^3)",
          positive=True),
    Field("k2", 3 * MATCHED_OMEGA**2, "1/s^2", "Gain on e2 (default 3 omega^2)", positive=True),
    Field("k3", 3 * MATCHED_OMEGA, "1/s", "Gain on e3 (default 3 omega)", positive=True),
], constraints=[
    Constraint(sp.Symbol("k2", positive=True) * sp.Symbol("k3", positive=True)
               > sp.Symbol("k1", positive=True),
               "s^3 + k3 s^2 + k2 s + k1 is Hurwitz iff (with k > 0) k2 k3 > k1 (Routh)"),
])
k1, k2, k3 = GAINS.symbols


def gains_for_bandwidth(omega: float) -> tuple[float, float, float]:
    """Gains (k1, k2, k3) placing the triple pole at -omega: (omega^3, 3 omega^2, 3 omega)."""
    return (omega**3, 3 * omega**2, 3 * omega)


def companion() -> sp.Matrix:
    """A(k): the closed-loop error chain e' = A(k) e."""
    return sp.Matrix([[0, 1, 0], [0, 0, 1], [-k1, -k2, -k3]])


@cache
def lyapunov_matrix() -> sp.Matrix:
    """P(k) solving A(k)^T P + P A(k) = -I, symbolic in the gains (positive definite
    wherever A(k) is Hurwitz)."""
    ps = sp.symbols("P11 P12 P13 P22 P23 P33", real=True)
    P = sp.Matrix([[ps[0], ps[1], ps[2]], [ps[1], ps[3], ps[4]], [ps[2], ps[4], ps[5]]])
    A = companion()
    eqs = list(A.T * P + P * A + sp.eye(3))
    sol = sp.solve(eqs, ps, dict=True)
    assert len(sol) == 1, sol
    return P.subs(sol[0]).applyfunc(sp.factor)


def law(derivation, h, p) -> ControlLaw:
    e = tracking_errors(derivation)
    v = REF[3] - k1 * e[0] - k2 * e[1] - k3 * e[2]
    return ControlLaw(u=(v - h) / p, p=p, parts={"v": v, "e": e, "h": h})


LYAPUNOV_OUTPUTS = ("e1", "e2", "e3", "V", "Vdot")


def lyapunov(derivation, control: ControlLaw) -> dict:
    """e, V = e^T P(k) e and V' = 2 e^T P(k) e' with e' along the true closed loop."""
    e = control.parts["e"]
    edot = error_derivatives(derivation, control.u)
    P = lyapunov_matrix()
    return {"e1": e[0], "e2": e[1], "e3": e[2], "V": (e.T * P * e)[0, 0],
            "Vdot": 2 * (e.T * P * edot)[0, 0]}


CONTROLLER = Controller(
    name="linearizing", order=2,
    title="exact feedback linearisation with pole placement (baseline)",
    gains=GAINS, gains_class="LinearizingGains", law=law, certificate=lyapunov,
    certificate_suffix="lyapunov",
    certificate_doc="e, V = e^T P(k) e (A(k)^T P + P A(k) = -I) and V' along the closed loop.",
    doc="Feedback linearisation with pole placement (no saturation): voltage u.",
    module=__name__)
