"""Baseline: super-twisting second-order sliding mode (Levant) on the flat error chain.

u = (v - h) / p with v = y*''' - lambda2 e3 - lambda1 e2 + w on the surface of the
paper's (33) and of ``sliding_bl``, sigma = e3 + lambda2 e2 + lambda1 e1, and the
super-twisting term

    w = -k1 |sigma|^(1/2) sign(sigma) + z,     z' = -k2 sign(sigma),

whose integral z is the controller state (``Controller.states``).  On the true closed
loop sigma' = w; with a model error sigma' = w + d(t), and the integral z absorbs d.
The input is continuous (z is an integral of the switching, |sigma|^(1/2) sign(sigma)
is continuous): no chattering, unlike the discontinuous reaching law of (33).

Gain rule (docs/SUPER_TWISTING.md, checked by tests/test_super_twisting_proof.py): with
zeta = (|sigma|^(1/2) sign(sigma), z) and Moreno and Osorio's quadratic form
V = zeta^T P zeta, P = [[4 k2 + k1^2, -k1], [-k1, 2]], every perturbation of z' with
|rho| <= L (the Lipschitz bound of d) gives V' <= -zeta^T Q zeta / |zeta1| with Q > 0
if and only if, at rho = +-L, k2 > L + 2 L^2 / k1^2.  The defaults take
k1 = 2 sqrt(L), k2 = 2 L (margin: k2 - L - 2 L^2 / k1^2 = L / 2).

Matched bandwidth: lambda1 = omega^2, lambda2 = 2 omega (the surface (s + omega)^2, as
``sliding_bl``) and L = phi omega^2 with phi = beta omega^2 the nested controller's
inner saturation (``sliding_bl``'s layer edge).  Then sigma = phi S, z = phi omega Z
and t = T / omega turn the super-twisting loop into the same loop
S_T = -2 |S|^(1/2) sign S + Z, Z_T = -2 sign S for every omega: it converges from the
layer edge in a time proportional to 1 / omega.  Beam balance (omega = 1, beta = 1.5): L = 1.5 rad/s^4.

Anti-windup with the voltage limit: z' = -k2 sign(sigma) while |u| <= u_max, z' = 0
while the voltage is clipped (conditional integration, as ``nested_integral``).  The
certificate is sigma, sigma' along the true, unlimited closed loop, and V.
"""

from __future__ import annotations

import math

import sympy as sp

from ..spec.vectors import Field, Vector
from .base import REF, ControlLaw, Controller, ControllerState, error_derivatives, tracking_errors

#: the bandwidth the defaults are matched to (the paper's nested controller, omega = 1)
MATCHED_OMEGA = 1.0
#: the nested controller's inner saturation level beta (paper: 1.5)
NESTED_BETA = 1.5
#: the gain rule's factors: k1 = K1_FACTOR sqrt(L), k2 = K2_FACTOR L
K1_FACTOR, K2_FACTOR = 2.0, 2.0


def lipschitz_bound(omega: float, beta: float = NESTED_BETA) -> float:
    """The stated Lipschitz bound of the perturbation, L = beta omega^4 (units of sigma'')."""
    if not (isinstance(omega, (int, float)) and math.isfinite(omega) and omega > 0):
        raise ValueError(f"omega must be a finite number > 0, got {omega!r}")
    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and beta > 0):
        raise ValueError(f"beta must be a finite number > 0, got {beta!r}")
    return float(beta) * float(omega) ** 4


def gains_for_bandwidth(omega: float, beta: float = NESTED_BETA) -> tuple[float, ...]:
    """(k1, k2, lambda1, lambda2) of the rule: k1 = 2 sqrt(L), k2 = 2 L, L = beta omega^4,
    surface (s + omega)^2.

    Raises
    ------
    ValueError
        If omega or beta is not a finite positive number.
    """
    L = lipschitz_bound(omega, beta)
    return (K1_FACTOR * math.sqrt(L), K2_FACTOR * L, float(omega) ** 2, 2.0 * float(omega))


def admissible_lipschitz(k1: float, k2: float) -> float:
    """The largest L the gains certify: the root of k2 = L + 2 L^2 / k1^2 (L > 0)."""
    if not (k1 > 0 and k2 > 0):
        raise ValueError(f"k1 and k2 must be > 0, got k1 = {k1!r}, k2 = {k2!r}")
    return (-k1**2 + math.sqrt(k1**4 + 8 * k1**2 * k2)) / 4


_D = gains_for_bandwidth(MATCHED_OMEGA)
GAINS = Vector("super_twisting", "gains", "super-twisting gains (k1, k2, lambda1, lambda2)", [
    Field("k1", _D[0], "rad^(1/2)/s^2",
          "Gain of |sigma|^(1/2) sign(sigma) (default 2 sqrt(L), L = beta omega^4)",
          positive=True),
    Field("k2", _D[1], "rad/s^4", "Gain of the integral z' = -k2 sign(sigma) (default 2 L)",
          positive=True),
    Field("lambda1", _D[2], "1/s^2", "Surface coefficient of e1 (default omega^2)",
          positive=True),
    Field("lambda2", _D[3], "1/s", "Surface coefficient of e2 (default 2 omega)",
          positive=True),
])
k1, k2, lam1, lam2 = GAINS.symbols

#: the integral of the super-twisting term (units of sigma', rad/s^3 on the beam)
STATES = (ControllerState("z_st", "[y]/s^3", "integral of -k2 sign(sigma)"),)
Z = STATES[0].symbol

#: Moreno and Osorio's P of V = zeta^T P zeta, zeta = (|sigma|^(1/2) sign(sigma), z)
P_MATRIX = sp.Matrix([[4 * k2 + k1**2, -k1], [-k1, 2]])


def surface(e) -> sp.Expr:
    return e[2] + lam2 * e[1] + lam1 * e[0]


def _root_sign(s: sp.Expr) -> sp.Expr:
    """|s|^(1/2) sign(s), unevaluated (Abs.eval would run signsimp on the whole law)."""
    with sp.evaluate(False):
        return sp.sqrt(sp.Abs(s)) * sp.sign(s)


def law(derivation, h, p) -> ControlLaw:
    if derivation.plant.n != 3:
        raise ValueError(f"super_twisting is designed for plants of order 3, not "
                         f"{derivation.plant.n}")
    e = tracking_errors(derivation)
    sigma = surface(e)
    w = -k1 * _root_sign(sigma) + Z
    v = REF[3] - lam2 * e[2] - lam1 * e[1] + w
    return ControlLaw(u=(v - h) / p, p=p, parts={"sigma": sigma, "v": v, "w": w, "h": h,
                                                 "e": e})


def dynamics(derivation, control: ControlLaw, u_applied, u_max) -> list:
    """z' = -k2 sign(sigma) while |u| <= u_max (the voltage is not clipped), else 0."""
    sigma = control.parts["sigma"]
    with sp.evaluate(False):
        return [sp.Piecewise((-k2 * sp.sign(sigma), sp.Abs(control.u) <= u_max), (0, True))]


SURFACE_OUTPUTS = ("sigma", "sigma_dot", "V")


def sliding_surface(derivation, control: ControlLaw) -> dict:
    """sigma, sigma' along the true, unlimited closed loop, and V = zeta^T P zeta."""
    sigma = control.parts["sigma"]
    zeta = sp.Matrix([_root_sign(sigma), Z])
    return {"sigma": sigma, "sigma_dot": surface(error_derivatives(derivation, control.u)),
            "V": (zeta.T * P_MATRIX * zeta)[0, 0]}


CONTROLLER = Controller(
    name="super_twisting", order=6, title="super-twisting sliding mode (baseline)",
    gains=GAINS, gains_class="SuperTwistingGains", law=law, certificate=sliding_surface,
    certificate_suffix="surface",
    certificate_doc="Sliding variable sigma, sigma' along the unlimited closed loop, and V.",
    doc="Super-twisting sliding mode (chattering-free): clipped voltage u and the integral's z'.",
    module=__name__, states=STATES, dynamics=dynamics)
