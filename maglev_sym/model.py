"""Symbolic plant model, eq. (1) of the paper, in SymPy.

This is the only equation taken from the paper as a *definition* (the model);
everything else in :mod:`maglev_sym` is derived from it.

State ``x = (x1, x2, x3)``: beam angle (rad), angular velocity (rad/s) and coil
current (A).  Input ``u``: coil voltage (V).
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "x1", "x2", "x3", "u", "t",
    "Ce", "J", "l", "m", "g", "r", "L", "R",
    "PLANT_SYMBOLS", "STATE", "alpha1", "alpha2",
    "vector_field", "drift", "input_field",
]

t = sp.Symbol("t", real=True)
x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
u = sp.Symbol("u", real=True)
STATE = sp.Matrix([x1, x2, x3])

Ce, J, l, m, g, r, L, R = sp.symbols("Ce J l m g r L R", positive=True)
#: plant parameters in the order of :class:`maglev_sym.parameters.PlantParams`
PLANT_SYMBOLS = (Ce, J, l, m, g, r, L, R)

#: alpha1 = Ce / (J l^2) and alpha2 = m g r / J, as defined after (2)
alpha1 = Ce / (J * l**2)
alpha2 = m * g * r / J


def vector_field() -> sp.Matrix:
    """Right-hand side f(x, u) of plant (1).

    Returns
    -------
    sympy.Matrix
        3x1 column ``(x2, Ce/J (x3/(l sin x1))^2 - m g r cos(x1)/J, (u - R x3)/L)``.
    """
    return sp.Matrix(
        [
            x2,
            Ce / J * (x3 / (l * sp.sin(x1))) ** 2 - m * g * r * sp.cos(x1) / J,
            u / L - R * x3 / L,
        ]
    )


def drift() -> sp.Matrix:
    """Drift f0(x) = f(x, 0) of the control-affine form f = f0 + f1 u."""
    return vector_field().subs(u, 0)


def input_field() -> sp.Matrix:
    """Input vector field f1 = df/du (constant: (0, 0, 1/L))."""
    return vector_field().diff(u)
