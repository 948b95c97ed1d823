"""Baseline: exact feedback linearisation with integral action, (s + omega)^4.

The flat error chain e1' = e2, e2' = e3, e3' = v of the linearizing input
u = (y*''' + v - h) / p is extended by the integral of the tracking error, z' = e1, and
v places the four poles of the chain (z, e1, e2, e3):

    v = -kz z - k1 e1 - k2 e2 - k3 e3,

so that the closed loop on the exact model is linear with characteristic polynomial
s^4 + k3 s^3 + k2 s^2 + k1 s + kz (Hurwitz iff the gains are positive and
k1 k2 k3 > k1^2 + k3^2 kz: Routh, which implies k2 k3 > k1).  It is the unsaturated
``nested_integral``: with k = (omega^4, 4 omega^3, 6 omega^2, 4 omega)
(:func:`gains_for_bandwidth`) both have the closed loop (s + omega)^4, and the defaults
take ``nested_integral``'s omega (5.5 rad/s on the beam balance, 20 rad/s on the
levitated ball: its ``gain_defaults``), so the two differ only in the nested saturations.

Anti-windup with the voltage limit: conditional integration, z' = e1 while the law's
voltage is within |u| <= u_max and z' = 0 while it is clipped (as ``nested_integral``).

The certificate is xi = (z, e1, e2, e3), the quadratic Lyapunov function
V = xi^T P(k) xi with P(k) the symbolic solution of A(k)^T P + P A(k) = -I (A(k) the
companion matrix of the gains), and V' = 2 xi^T P(k) xi' along the *true*, unlimited
closed loop (plant with this input, z' = e1); on the exact model V' = -|xi|^2
(tests/test_integral_baselines.py).  Design and measured results:
docs/INTEGRAL_BASELINES.md.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..spec.vectors import Constraint, Field, Vector
from .base import REF, ControlLaw, Controller, ControllerState, error_derivatives, tracking_errors
from .nested_integral import DEFAULT_OMEGA


def gains_for_bandwidth(omega: float) -> tuple[float, float, float, float]:
    """Gains (kz, k1, k2, k3) placing the quadruple pole at -omega:
    (omega^4, 4 omega^3, 6 omega^2, 4 omega)."""
    return (omega**4, 4 * omega**3, 6 * omega**2, 4 * omega)


_D = gains_for_bandwidth(DEFAULT_OMEGA)
_pos = {"positive": True}
_kz, _k1, _k2, _k3 = (sp.Symbol(n, **_pos) for n in ("kz", "k1", "k2", "k3"))
GAINS = Vector("linearizing_integral", "gains", "pole-placement gains with integral action "
               "(kz, k1, k2, k3)", [
    Field("kz", _D[0], "1/s^4", "Gain on the integral z of e1 (default omega^4)", positive=True),
    Field("k1", _D[1], "1/s^3", "Gain on e1 (default 4 omega^3)", positive=True),
    Field("k2", _D[2], "1/s^2", "Gain on e2 (default 6 omega^2)", positive=True),
    Field("k3", _D[3], "1/s", "Gain on e3 (default 4 omega)", positive=True),
], constraints=[
    # Routh: k2 k3 > k1 and k1 (k2 k3 - k1) > k3^2 kz; with k > 0 the second implies the first
    Constraint(_k1 * _k2 * _k3 > _k1**2 + _k3**2 * _kz,
               "s^4 + k3 s^3 + k2 s^2 + k1 s + kz is Hurwitz iff (with k > 0) "
               "k1 k2 k3 > k1^2 + k3^2 kz (Routh)"),
])
kz, k1, k2, k3 = GAINS.symbols

#: the integral of the tracking error e1 = x1 - x1* (rad s on the beam balance)
STATES = (ControllerState("z_li", "s*[y]", "integral of the tracking error e1"),)
Z = STATES[0].symbol


def companion() -> sp.Matrix:
    """A(k): the closed-loop chain xi' = A(k) xi, xi = (z, e1, e2, e3)."""
    return sp.Matrix([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-kz, -k1, -k2, -k3]])


@cache
def lyapunov_matrix() -> sp.Matrix:
    """P(k) solving A(k)^T P + P A(k) = -I, symbolic in the gains (positive definite
    wherever A(k) is Hurwitz)."""
    idx = [(i, j) for i in range(4) for j in range(i, 4)]
    ps = sp.symbols(" ".join(f"P{i + 1}{j + 1}" for i, j in idx), real=True)
    P = sp.zeros(4, 4)
    for s, (i, j) in zip(ps, idx):
        P[i, j] = P[j, i] = s
    A = companion()
    sol = sp.solve(list(A.T * P + P * A + sp.eye(4)), ps, dict=True)
    if len(sol) != 1:
        raise RuntimeError(f"the Lyapunov equation has {len(sol)} solutions, expected 1")
    return P.subs(sol[0]).applyfunc(sp.factor)


def law(derivation, h, p) -> ControlLaw:
    if derivation.plant.n != 3:
        raise ValueError(f"linearizing_integral is designed for plants of order 3, not "
                         f"{derivation.plant.n}")
    e = tracking_errors(derivation)
    v = -kz * Z - k1 * e[0] - k2 * e[1] - k3 * e[2]
    return ControlLaw(u=(REF[3] + v - h) / p, p=p, parts={"v": v, "e": e, "h": h})


def dynamics(derivation, control: ControlLaw, u_applied, u_max) -> list:
    """z' = e1 while |u| <= u_max (the voltage is not clipped), else 0 (anti-windup)."""
    e1 = control.parts["e"][0]
    # unevaluated: Abs.eval would run signsimp on the whole law
    with sp.evaluate(False):
        return [sp.Piecewise((e1, sp.Abs(control.u) <= u_max), (0, True))]


LYAPUNOV_OUTPUTS = ("xi1", "xi2", "xi3", "xi4", "V", "Vdot")


def lyapunov(derivation, control: ControlLaw) -> dict:
    """xi = (z, e), V = xi^T P(k) xi and V' = 2 xi^T P(k) xi' with xi' along the true,
    unlimited closed loop (z' = e1)."""
    e = control.parts["e"]
    xi = sp.Matrix([Z, e[0], e[1], e[2]])
    xidot = sp.Matrix([e[0]]).col_join(error_derivatives(derivation, control.u))
    P = lyapunov_matrix()
    out = {f"xi{i + 1}": xi[i] for i in range(4)}
    out["V"] = (xi.T * P * xi)[0, 0]
    out["Vdot"] = 2 * (xi.T * P * xidot)[0, 0]
    return out


CONTROLLER = Controller(
    name="linearizing_integral", order=8,
    title="exact feedback linearisation with integral action, (s + omega)^4 (baseline)",
    gains=GAINS, gains_class="LinearizingIntegralGains", law=law, certificate=lyapunov,
    certificate_suffix="lyapunov",
    certificate_doc="xi = (z, e), V = xi^T P(k) xi (A(k)^T P + P A(k) = -I) and V' along "
                    "the unlimited closed loop.",
    doc="Feedback linearisation with integral action: clipped voltage u and the integral's z'.",
    module=__name__, states=STATES, dynamics=dynamics)
