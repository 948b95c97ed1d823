"""Cascade controller: PD on the flat output, the flat inverse to a current set-point, and a
proportional current loop.

Outer loop: the flat acceleration asked for, a = y*'' - kp e1 - kd e2 (PD on y, with the
reference's acceleration as feedforward).  Middle: the current i* that gives F_n = a at
the present (x1, x2): the plant's flat inverse (branch x_n >= 0), its radicand clamped at
0 where no current can give a.  Inner loop: the voltage that makes the current converge
to i* at the rate wc, x_n' = wc (i* - x_n), solved from the plant's last equation.
"""

import sympy as sp

from ..spec.vectors import Constraint, Field, Vector
from .base import REF, ControlLaw, Controller, error_derivatives, tracking_errors

GAINS = Vector("cascade", "gains", "cascade gains (kp, kd, wc)", [
    Field("kp", 1.0, "1/s^2", "outer loop: gain on e1", positive=True),
    Field("kd", 2.0, "1/s", "outer loop: gain on e2", positive=True),
    Field("wc", 20.0, "1/s", "current loop bandwidth", positive=True),
], constraints=[Constraint(sp.Symbol("wc", positive=True) > 4 * sp.Symbol("kd", positive=True),
                           "the current loop must be faster than the outer loop")])
kp, kd, wc = GAINS.symbols


def law(derivation, h, p):
    plant = derivation.plant
    x = plant.state_symbols
    e = tracking_errors(derivation)
    a = REF[2] - kp * e[0] - kd * e[1]
    W = derivation.radicand()
    inv = derivation.flat_inverse(1)[-1].subs(sp.sqrt(W), sp.sqrt(sp.Max(0, W)))
    F = derivation.FLAT
    i_ref = inv.subs({F[0]: x[0], F[1]: x[1], F[2]: a})
    f = plant.vector_field()[-1]
    b = sp.diff(f, plant.u)
    u = (wc * (i_ref - x[-1]) - f.subs(plant.u, 0)) / b
    return ControlLaw(u=u, p=p, parts={"e": e, "i_ref": i_ref})


def certificate(derivation, control):
    e = control.parts["e"]
    edot = error_derivatives(derivation, control.u)
    V = (kp * e[0] ** 2 + e[1] ** 2) / 2
    return {"i_err": control.parts["i_ref"] - derivation.plant.state_symbols[-1],
            "V": V, "Vdot": kp * e[0] * edot[0] + e[1] * edot[1]}


CONTROLLER = Controller(name="cascade", order=20, title="cascade: PD, flat inverse, current loop",
                        gains=GAINS, gains_class="CascadeGains", law=law,
                        certificate=certificate, certificate_suffix="lyapunov",
                        certificate_doc="Current error, V = (kp e1^2 + e2^2)/2 and V'.",
                        doc="Cascade controller: voltage u.", module=__name__)
