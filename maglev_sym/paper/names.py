"""The beam-balance plant, its flatness and the paper's two controllers, under the paper's names.

Nothing here is derived anew: the plant is declared in :mod:`maglev_sym.plants.beam_balance`,
its flatness derived by :func:`maglev_sym.symbolic.flatness.derive` (Lie derivatives of the
flat output, never copied from the paper) and the controllers declared in
:mod:`maglev_sym.controllers`.  This module exposes them as the symbols (1), the maps
(2)-(7) and the laws (16), (33) of the paper, for the paper check and the tests; ``h_p``
and the laws take ``form="printed"`` to use the printed (7) instead (comparison only).
"""

from __future__ import annotations

import sympy as sp

from ..controllers import ControlLaw, get_controller, nested, sliding, tracking_errors
from ..plants.beam_balance import PARAMS, PLANT, alpha1, alpha2, vector_field, x1, x2, x3
from ..references import t
from ..symbolic.flatness import derive, flat_symbols, lie_derivative
from .printed import printed_h_p_state

__all__ = [
    "x1", "x2", "x3", "u", "t", "Ce", "J", "l", "m", "g", "r", "L", "R", "PLANT_SYMBOLS",
    "STATE", "alpha1", "alpha2", "vector_field", "drift", "input_field", "F1s", "F2s", "F3s",
    "FLAT", "flat_map", "flat_inverse", "h_state", "p_state", "h_flat", "p_flat",
    "flat_dynamics", "magnetic_term", "singular_conditions", "equilibrium", "lie_derivative",
    "NESTED_GAIN_SYMBOLS", "SLIDING_GAIN_SYMBOLS", "T_MATRIX", "nested_virtual_input", "h_p",
    "scaled_coordinates", "closed_loop_flat_derivative", "nested_saturation", "sliding_mode",
    "lyapunov_nested", "sliding_surface",
]


def _d():
    return derive(PLANT)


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


# ------------------------------------------------------------------ flatness (2)-(7)
F1s, F2s, F3s = flat_symbols(3)
FLAT = sp.Matrix([F1s, F2s, F3s])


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


# ------------------------------------------------------------------ the paper's controllers
NESTED_GAIN_SYMBOLS = nested.GAINS.symbols
SLIDING_GAIN_SYMBOLS = sliding.GAINS.symbols
T_MATRIX = nested.T_MATRIX
nested_virtual_input = nested.virtual_input


def h_p(form: str = "derived", derivation=None) -> tuple[sp.Expr, sp.Expr]:
    """h, p in state form: derived, or the paper's printed (7) (comparison only)."""
    d = derivation or _d()
    if form == "derived":
        return d.h_state, d.p_state
    if form == "printed":
        return printed_h_p_state(d.flat_map)
    raise ValueError(f"form must be 'derived' or 'printed', got {form!r}")


def scaled_coordinates(e: sp.Matrix | None = None) -> sp.Matrix:
    """q~ = T diag(1, 1/omega, 1/omega^2) e (default e: the beam's tracking errors)."""
    return nested.scaled_coordinates(tracking_errors(_d()) if e is None else e)


def closed_loop_flat_derivative(u_expr: sp.Expr) -> sp.Matrix:
    """dF/dt along the beam-balance plant with input ``u_expr`` (unsimplified)."""
    return _d().closed_loop_flat_derivative(u_expr)


def _law(name: str, form: str) -> ControlLaw:
    d = _d()
    h, p = h_p(form, d)
    return get_controller(name).derive(d, h, p)


def nested_saturation(form: str = "derived") -> dict[str, sp.Expr]:
    """Nested-saturation law on the beam: ``u``, ``v``, ``q``, ``h``, ``p``."""
    c = _law("nested", form)
    return {"u": c.u, "p": c.p, **c.parts}


def sliding_mode(form: str = "derived") -> dict[str, sp.Expr]:
    """Sliding-mode law (33) on the beam: ``u``, ``sigma``, ``h``, ``p``."""
    c = _law("sliding", form)
    return {"u": c.u, "p": c.p, **c.parts}


def lyapunov_nested(form: str = "derived") -> dict[str, sp.Expr]:
    """V1, V2, V3, V and their derivatives along the beam's closed loop."""
    return nested.lyapunov(_d(), _law("nested", form))


def sliding_surface(form: str = "derived") -> dict[str, sp.Expr]:
    """sigma of (33) and its time derivative along the beam's closed loop."""
    return sliding.sliding_surface(_d(), _law("sliding", form))
