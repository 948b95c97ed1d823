"""Symbols of the beam-balance plant (1), for the paper check and the tests.

The plant is declared in :mod:`maglev_sym.plants.beam_balance`; this module re-exports
its symbols and fields under the paper's names.
"""

from __future__ import annotations

import sympy as sp

from ..plants.beam_balance import PARAMS, PLANT, alpha1, alpha2, vector_field, x1, x2, x3
from ..references import t

__all__ = [
    "x1", "x2", "x3", "u", "t",
    "Ce", "J", "l", "m", "g", "r", "L", "R",
    "PLANT_SYMBOLS", "STATE", "alpha1", "alpha2",
    "vector_field", "drift", "input_field",
]

u = PLANT.u
STATE = PLANT.STATE
#: plant parameters in the order of :class:`maglev_sym.runtime.parameters.PlantParams`
PLANT_SYMBOLS = PARAMS.symbols
Ce, J, l, m, g, r, L, R = PLANT_SYMBOLS


def drift() -> sp.Matrix:
    """Drift f0(x) = f(x, 0) of the control-affine form f = f0 + f1 u."""
    return vector_field().subs(u, 0)


def input_field() -> sp.Matrix:
    """Input vector field f1 = df/du (constant: (0, 0, 1/L))."""
    return vector_field().diff(u)
