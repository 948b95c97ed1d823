"""Flatness of plant (1), derived: flat coordinates, their inverse, h and p.

The flat output is the beam angle F1 = x1.  The remaining flat coordinates are
obtained by differentiating along the vector field (never copied from the paper):

* F2 = L_f F1 = x2,
* F3 = L_f F2 = x2' (the beam's angular acceleration),
* F3' = L_{f0} F3 + (L_{f1} F3) u =: h(x) + p(x) u.

``h`` and ``p`` are given both in the *state form* h(x), p(x) (valid for either
sign of the current x3) and in the *flat form* h(F), p(F), which needs the
inverse map and therefore a branch choice for the current (x3 >= 0).
"""

from __future__ import annotations

import sympy as sp

from .model import STATE, L, R, alpha1, alpha2, drift, input_field, vector_field, x1, x2, x3

__all__ = [
    "F1s", "F2s", "F3s", "FLAT",
    "flat_map", "flat_inverse", "h_state", "p_state", "h_flat", "p_flat",
    "flat_dynamics", "magnetic_term", "singular_conditions", "equilibrium",
]

F1s, F2s, F3s = sp.symbols("F1 F2 F3", real=True)
FLAT = sp.Matrix([F1s, F2s, F3s])


def lie_derivative(scalar: sp.Expr, field: sp.Matrix) -> sp.Expr:
    """Lie derivative of ``scalar`` along ``field`` in the state (x1, x2, x3)."""
    return (sp.Matrix([scalar]).jacobian(STATE) * field)[0, 0]


def flat_map() -> sp.Matrix:
    """Flat coordinates F(x) = (x1, L_f x1, L_f^2 x1), eq. (2), derived.

    F3 = x2' does not depend on u, which is what makes x1 a flat output of
    relative degree 3.
    """
    f = vector_field()
    F1 = x1
    F2 = lie_derivative(F1, f)
    F3 = sp.expand(lie_derivative(F2, f))
    assert not F3.has(sp.Symbol("u", real=True)), "F3 must not depend on u"
    return sp.Matrix([F1, F2, F3])


def magnetic_term(F: sp.Matrix | None = None) -> sp.Expr:
    """W = F3 + alpha2 cos F1 = alpha1 x3^2 / sin^2 x1 >= 0.

    W is the magnetic part of the beam's acceleration; the current is real only
    where W >= 0 and it is zero exactly where W = 0.
    """
    F = FLAT if F is None else F
    return F[2] + alpha2 * sp.cos(F[0])


def flat_inverse(branch: int = 1) -> sp.Matrix:
    """Inverse of (2): x(F), eq. (3), derived by solving F3(x) = F3 for x3.

    Parameters
    ----------
    branch : {+1, -1}
        Sign of the current.  F3 depends on x3 only through x3^2, so the map
        x -> F is two-to-one; ``+1`` (x3 >= 0) is the paper's choice in (3).

    Returns
    -------
    sympy.Matrix
        ``(F1, F2, branch * |sin F1| sqrt(W / alpha1))`` with W = F3 + alpha2 cos F1.
    """
    if branch not in (1, -1):
        raise ValueError(f"branch must be +1 or -1, got {branch!r}")
    F = flat_map()
    sols = sp.solve(sp.Eq(F[2], F3s), x3)
    # the solutions are +/- sqrt(...) * sin(x1); pick the one with the sign of `branch`
    # where sin x1 > 0, then write it with |sin x1| so that it holds for either sign of sin x1.
    chosen = [s for s in sols if (s.subs({x1: 0.3, F3s: 1.0, x2: 0}).subs(_NUMERIC_SAMPLE) > 0)
              == (branch > 0)]
    assert len(chosen) == 1, sols
    s = chosen[0].subs(x1, F1s)
    # sympy returns sqrt(...)*sin(F1): replace sin(F1) by |sin(F1)| to get the branch everywhere
    s = sp.simplify(s / sp.sin(F1s)) * sp.Abs(sp.sin(F1s))
    return sp.Matrix([F1s, F2s, s])


# a positive numeric sample of the parameters, used only to pick a branch above
_NUMERIC_SAMPLE = {sym: 1 for sym in (alpha1.free_symbols | alpha2.free_symbols | {L, R})}


def h_state() -> sp.Expr:
    """Drift part of F3': h(x) = L_{f0} F3 (state form, valid for any sign of x3)."""
    return sp.simplify(lie_derivative(flat_map()[2], drift()))


def p_state() -> sp.Expr:
    """Input gain of F3': p(x) = L_{f1} F3 = 2 alpha1 x3 / (L sin^2 x1).

    p vanishes exactly when the current is zero (x3 = 0) and is undefined at zero
    air gap (sin x1 = 0); its sign is the sign of x3.
    """
    return sp.simplify(lie_derivative(flat_map()[2], input_field()))


def _to_flat(expr: sp.Expr, branch: int = 1) -> sp.Expr:
    inv = flat_inverse(branch)
    return expr.subs({x3: inv[2]}).subs({x1: F1s, x2: F2s})


def h_flat(branch: int = 1) -> sp.Expr:
    """h in flat coordinates, h(F1, F2, F3) (independent of the branch)."""
    return sp.simplify(_to_flat(h_state(), branch))


def p_flat(branch: int = 1) -> sp.Expr:
    """p in flat coordinates, p(F1, F3), for the current sign ``branch``."""
    return sp.simplify(_to_flat(p_state(), branch))


def flat_dynamics(u_sym: sp.Symbol | None = None, branch: int = 1) -> sp.Matrix:
    """Flat dynamics (4): F' = (F2, F3, h(F) + p(F) u)."""
    u_sym = sp.Symbol("u", real=True) if u_sym is None else u_sym
    return sp.Matrix([F2s, F3s, h_flat(branch) + p_flat(branch) * u_sym])


def singular_conditions() -> dict[str, sp.Expr]:
    """The singular set of the plant and of the linearizing input, as expressions = 0.

    Returns
    -------
    dict
        ``{"zero_air_gap": sin(x1), "zero_current": W(F)}``, each meaning the set
        where that expression vanishes.

    Notes
    -----
    * ``sin x1 = 0`` -- zero air gap: the magnet touches the coil, the force
      Ce (x3 / (l sin x1))^2 is unbounded and plant (1) itself is undefined.
    * ``F3 + alpha2 cos F1 = 0`` -- equivalently ``x3 = 0`` when sin x1 != 0: no
      current, so no magnetic force, and the voltage has no instantaneous effect
      on the beam's jerk: p = 0 and the linearizing input (8) does not exist.
      Where ``F3 + alpha2 cos F1 < 0`` no real current produces the requested
      acceleration, so the inverse (3) does not exist either.
    """
    return {"zero_air_gap": sp.sin(x1), "zero_current": magnetic_term()}


def equilibrium(angle: sp.Expr | float, branch: int = 1) -> tuple[sp.Expr, sp.Expr]:
    """Equilibrium current and voltage that hold the beam at ``angle``.

    Setting x2 = 0 and x2' = 0 in (1) gives x3^2 = (alpha2/alpha1) cos(x1) sin^2(x1),
    which has a real solution only for cos(x1) >= 0; x3' = 0 gives u = R x3.

    Returns
    -------
    (current, voltage) : tuple of sympy expressions (A, V)
    """
    inv = flat_inverse(branch)
    i_eq = inv[2].subs({F1s: angle, F2s: 0, F3s: 0})
    return sp.simplify(i_eq), sp.simplify(R * i_eq)
