"""Flatness of the beam-balance plant (2)-(7): the generic derivation, under the paper's names.

The derivation itself is :mod:`maglev_sym.symbolic.flatness` (Lie derivatives of the
flat output, never copied from the paper); this module exposes its results for the
beam balance as functions named after the paper's objects.
"""

from __future__ import annotations

import sympy as sp

from ..plants.beam_balance import PLANT
from ..symbolic.flatness import flat_symbols, lie_derivative

__all__ = [
    "F1s", "F2s", "F3s", "FLAT",
    "flat_map", "flat_inverse", "h_state", "p_state", "h_flat", "p_flat",
    "flat_dynamics", "magnetic_term", "singular_conditions", "equilibrium", "lie_derivative",
]

F1s, F2s, F3s = flat_symbols(3)
FLAT = sp.Matrix([F1s, F2s, F3s])


def _d():
    return PLANT.derivation()


def flat_map() -> sp.Matrix:
    """Flat coordinates F(x) = (x1, L_f x1, L_f^2 x1), eq. (2), derived."""
    return _d().flat_map


def magnetic_term(F: sp.Matrix | None = None) -> sp.Expr:
    """W = F3 + alpha2 cos F1 = alpha1 x3^2 / sin^2 x1 >= 0 (zero iff zero current)."""
    return _d().magnetic_term if F is None else _d().magnetic(F)


def flat_inverse(branch: int = 1) -> sp.Matrix:
    """Inverse of (2): ``(F1, F2, branch * |sin F1| sqrt(W / alpha1))``, eq. (3), derived."""
    return _d().flat_inverse(branch)


def h_state() -> sp.Expr:
    """Drift part of F3': h(x) = L_{f0} F3 (state form, valid for any sign of x3)."""
    return _d().h_state


def p_state() -> sp.Expr:
    """Input gain of F3': p(x) = L_{f1} F3 = 2 alpha1 x3 / (L sin^2 x1)."""
    return _d().p_state


def h_flat(branch: int = 1) -> sp.Expr:
    """h in flat coordinates, h(F1, F2, F3) (independent of the branch)."""
    return _d().h_flat(branch)


def p_flat(branch: int = 1) -> sp.Expr:
    """p in flat coordinates, p(F1, F3), for the current sign ``branch``."""
    return _d().p_flat(branch)


def flat_dynamics(u_sym: sp.Symbol | None = None, branch: int = 1) -> sp.Matrix:
    """Flat dynamics (4): F' = (F2, F3, h(F) + p(F) u)."""
    out = _d().flat_dynamics(branch)
    return out if u_sym is None else out.subs(PLANT.u, u_sym)


def singular_conditions() -> dict[str, sp.Expr]:
    """``{"zero_air_gap": sin(x1), "zero_current": W(F)}``, each vanishing on that set.

    * ``sin x1 = 0`` -- zero air gap: the force Ce (x3 / (l sin x1))^2 is unbounded.
    * ``F3 + alpha2 cos F1 = 0`` -- zero current: p = 0 and the linearizing input (8)
      does not exist; where it is < 0 no real current gives the acceleration.
    """
    return _d().singular_conditions()


def equilibrium(angle, branch: int = 1) -> tuple[sp.Expr, sp.Expr]:
    """Equilibrium current and voltage that hold the beam at ``angle`` (A, V)."""
    return _d().equilibrium(angle, branch)
