"""Baseline: boundary-layer sliding mode (chattering-free, stateless).

u = (v - h) / p with v = y*''' - lambda2 e3 - lambda1 e2 - W sat(sigma / phi), where
sat clips to [-1, 1] and sigma = e3 + lambda2 e2 + lambda1 e1 is the surface of the
paper's (33).  On the true closed loop sigma' = -W sign(sigma) outside the layer
|sigma| > phi (the paper's reaching law) and sigma' = -(W / phi) sigma inside it, so
the input is continuous and does not chatter.

The boundary layer is the stateless chattering-free alternative; the super-twisting
algorithm (v = -k1 |sigma|^(1/2) sign(sigma) + z, z' = -k2 sign(sigma)) needs an
integral state and is its own plugin, :mod:`maglev_sym.controllers.super_twisting`.

Matched bandwidth (docs/CONTROLLERS.md): inside the layer the error chain is linear with
characteristic polynomial (s + W/phi)(s^2 + lambda2 s + lambda1).  The defaults
lambda1 = omega^2, lambda2 = 2 omega, W / phi = omega with omega = 1 give
(s + omega)^3, the linearisation of the paper's nested controller (16).  With these
lambdas sigma = omega^2 q1 (q1 of (13), time-scaled), so the layer edge phi =
beta omega^2 = 1.5 is where the nested controller's inner saturation engages.
"""

from __future__ import annotations

import sympy as sp

from ..spec.vectors import Field, Vector
from .base import REF, ControlLaw, Controller, error_derivatives, sat, tracking_errors

#: the bandwidth the defaults are matched to (the paper's nested controller, omega = 1)
MATCHED_OMEGA = 1.0
#: the nested controller's inner saturation level beta (paper: 1.5)
NESTED_BETA = 1.5

GAINS = Vector("sliding_bl", "gains", "boundary-layer sliding-mode gains (W, phi, lambda1, "
               "lambda2)", [
    Field("W", NESTED_BETA * MATCHED_OMEGA**3, "rad/s^3",
          "Reaching rate outside the layer (sigma' = -W sign(sigma)); default omega phi",
          positive=True),
    Field("phi", NESTED_BETA * MATCHED_OMEGA**2, "rad/s^2",
          "Boundary-layer half width (default beta omega^2: the nested inner saturation)",
          positive=True),
    Field("lambda1", MATCHED_OMEGA**2, "1/s^2", "Surface coefficient of e1 (default omega^2)",
          positive=True),
    Field("lambda2", 2 * MATCHED_OMEGA, "1/s", "Surface coefficient of e2 (default 2 omega)",
          positive=True),
])
W, phi, lam1, lam2 = GAINS.symbols


def gains_for_bandwidth(omega: float, beta: float = NESTED_BETA) -> tuple[float, ...]:
    """(W, phi, lambda1, lambda2) giving (s + omega)^3 in the layer, edge beta omega^2."""
    return (beta * omega**3, beta * omega**2, omega**2, 2 * omega)


def surface(e) -> sp.Expr:
    return e[2] + lam2 * e[1] + lam1 * e[0]


def law(derivation, h, p) -> ControlLaw:
    e = tracking_errors(derivation)
    sigma = surface(e)
    v = REF[3] - lam2 * e[2] - lam1 * e[1] - W * sat(sigma / phi, 1)
    return ControlLaw(u=(v - h) / p, p=p, parts={"sigma": sigma, "v": v, "h": h})


SURFACE_OUTPUTS = ("sigma", "sigma_dot")


def sliding_surface(derivation, control: ControlLaw) -> dict:
    """sigma and its time derivative along the true closed loop."""
    return {"sigma": control.parts["sigma"],
            "sigma_dot": surface(error_derivatives(derivation, control.u))}


CONTROLLER = Controller(
    name="sliding_bl", order=4, title="boundary-layer sliding mode (baseline)",
    gains=GAINS, gains_class="SlidingBLGains", law=law, certificate=sliding_surface,
    certificate_suffix="surface",
    certificate_doc="Sliding variable sigma and sigma' along the closed loop.",
    doc="Boundary-layer sliding-mode controller (chattering-free): voltage u.",
    module=__name__)
