"""Flatness of a declared plant, derived generically (never copied from a paper).

For a plant ``x' = f0(x) + g(x) u`` with flat output y of full relative degree n:

* F1 = y, F_{k+1} = L_f F_k (k < n), none of which depends on u;
* F_n' = L_{f0} F_n + (L_g F_n) u =: h(x) + p(x) u;
* the inverse x(F): the chain plants here have F_k = x_k for k < n, and F_n depends on
  the last state (the current) through its square, so x_n = +-S(F): the branch of the
  sign of the current is chosen at the plant's nominal state, and the plant's gap
  function is written with an absolute value so that one formula holds for either
  sign of the gap;
* the *magnetic term* W(F) >= 0 (the radicand's sign: a real current exists iff W >= 0,
  and the current is zero iff W = 0);
* the singular set {gap = 0} U {W = 0} and the equilibrium (current and input that hold
  the flat output at rest).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

__all__ = ["lie_derivative", "PlantDerivation", "derive", "flat_symbols", "simplify_rational"]


def simplify_rational(expr: sp.Expr) -> sp.Expr:
    """``sp.simplify`` with each trigonometric function application held as a symbol.

    The derivation needs the rational simplification (common denominator, cancelled
    factors, signs factored out), not trigonometric identities: with sin(x1), cos(x1)...
    frozen, ``simplify`` skips its trigonometric passes (>90% of its time on the beam
    balance's h) and, on the registered plants, returns the very expression that
    ``sp.simplify`` returns (tests/test_flatness_fast.py).  Valid for any expression: an
    identity of rational functions of independent symbols holds on substituting them back.
    """
    trig = sorted(expr.atoms(sp.functions.elementary.trigonometric.TrigonometricFunction),
                  key=sp.default_sort_key)
    if not trig:
        return sp.simplify(expr)
    held = {a: sp.Dummy(str(a)) for a in trig}
    back = {d: a for a, d in held.items()}
    return sp.simplify(expr.xreplace(held)).xreplace(back)


def lie_derivative(scalar: sp.Expr, field: sp.Matrix, state: sp.Matrix) -> sp.Expr:
    """Lie derivative of ``scalar`` along ``field`` in the coordinates ``state``."""
    return (sp.Matrix([scalar]).jacobian(state) * field)[0, 0]


def flat_symbols(n: int) -> tuple[sp.Symbol, ...]:
    """The flat coordinates F1..Fn as real symbols."""
    return tuple(sp.symbols(" ".join(f"F{i + 1}" for i in range(n)), real=True))


@dataclass(frozen=True)
class PlantDerivation:
    """The derived objects of one plant (all SymPy; built once per plant by :func:`derive`)."""

    plant: object
    FLAT: sp.Matrix
    flat_map: sp.Matrix
    h_state: sp.Expr
    p_state: sp.Expr
    magnetic_term: sp.Expr
    inverse_plus: sp.Matrix
    inverse_minus: sp.Matrix

    # ---------------------------------------------------------------- views
    def flat_inverse(self, branch: int = 1) -> sp.Matrix:
        """x(F) for the current sign ``branch`` (+1: x_n >= 0, the paper's choice)."""
        if branch not in (1, -1):
            raise ValueError(f"branch must be +1 or -1, got {branch!r}")
        return self.inverse_plus if branch == 1 else self.inverse_minus

    def to_flat(self, expr: sp.Expr, branch: int = 1) -> sp.Expr:
        """``expr(x)`` written in flat coordinates, for the current sign ``branch``."""
        inv = self.flat_inverse(branch)
        X = self.plant.state_symbols
        return expr.subs({X[-1]: inv[-1]}).subs(dict(zip(X[:-1], self.FLAT[:-1])))

    def h_flat(self, branch: int = 1) -> sp.Expr:
        return sp.simplify(self.to_flat(self.h_state, branch))

    def p_flat(self, branch: int = 1) -> sp.Expr:
        return sp.simplify(self.to_flat(self.p_state, branch))

    def flat_dynamics(self, branch: int = 1) -> sp.Matrix:
        """F' = (F2, ..., Fn, h(F) + p(F) u)."""
        F = self.FLAT
        return sp.Matrix(list(F[1:]) + [self.h_flat(branch) + self.p_flat(branch) * self.plant.u])

    def singular_conditions(self) -> dict[str, sp.Expr]:
        """``{"zero_air_gap": gap(x), "zero_current": W(F)}``: each vanishes on that set."""
        return {"zero_air_gap": self.plant.gap, "zero_current": self.magnetic_term}

    def magnetic(self, F: sp.Matrix) -> sp.Expr:
        """W evaluated at flat coordinates ``F`` (expressions or numbers)."""
        return self.magnetic_term.subs(dict(zip(self.FLAT, F)), simultaneous=True)

    def equilibrium(self, output, branch: int = 1) -> tuple[sp.Expr, sp.Expr]:
        """(current, input) that hold the flat output at rest at ``output``."""
        inv = self.flat_inverse(branch)
        rest = {s: 0 for s in self.FLAT[1:]}
        i_eq = inv[-1].subs({self.FLAT[0]: output, **rest})
        f = self.plant.vector_field()
        u_sol = sp.solve(f[-1], self.plant.u)
        assert len(u_sol) == 1, u_sol
        return sp.simplify(i_eq), sp.simplify(u_sol[0].subs(self.plant.state_symbols[-1], i_eq))

    def closed_loop_flat_derivative(self, u_expr: sp.Expr) -> sp.Matrix:
        """dF/dt along the plant with input ``u_expr``: J_F(x) f(x, u), not simplified.

        Kept unsimplified on purpose: evaluated numerically it goes through the plant
        and the controller, so it checks that the linearization really cancels h.
        """
        return self.flat_map.jacobian(self.plant.STATE) * self.plant.vector_field().subs(
            self.plant.u, u_expr)

    def radicand(self) -> sp.Expr:
        """The expression under the square root of the inverse (its domain check)."""
        r = [a.base for a in self.inverse_plus[-1].atoms(sp.Pow)
             if a.exp == sp.Rational(1, 2) and a.base.has(self.FLAT[-1])]
        assert len(r) == 1, self.inverse_plus[-1]
        return r[0]


def _nominal_subs(plant) -> dict:
    subs = {f.symbol: f.default for f in plant.params.fields}
    subs.update({f.symbol: f.default for f in plant.state})
    return subs


@cache
def derive(plant) -> PlantDerivation:
    """Derive the flatness objects of ``plant`` (see the module docstring)."""
    X = plant.STATE
    n = plant.n
    f = plant.vector_field()
    u = plant.u
    f0, g = f.subs(u, 0), f.diff(u)
    FLAT = sp.Matrix(flat_symbols(n))
    F = [plant.flat_output]
    for _ in range(n - 1):
        F.append(lie_derivative(F[-1], f, X))
    F[-1] = sp.expand(F[-1])
    for k, Fk in enumerate(F):
        if Fk.has(u):
            raise ValueError(f"{plant.name}: F{k + 1} depends on u: the flat output does not "
                             "have full relative degree")
    for k in range(n - 1):
        if sp.simplify(F[k] - X[k]) != 0:
            raise NotImplementedError(f"{plant.name}: F{k + 1} = {F[k]} is not x{k + 1}; only "
                                      "chain-form plants are supported")
    flat_map = sp.Matrix(F)
    h = simplify_rational(lie_derivative(F[-1], f0, X))
    p = simplify_rational(lie_derivative(F[-1], g, X))
    if sp.simplify(p) == 0:  # with the trigonometric identities (cheap: p is simple)
        raise ValueError(f"{plant.name}: u does not reach F{n}'")
    nominal = _nominal_subs(plant)
    current = X[-1]
    lower = dict(zip(X[:-1], FLAT[:-1]))
    # the inverse: solve F_n(x) = F_n for the current, choose the branch by its sign at
    # the nominal point, then |gap| instead of gap so that it holds for either sign of it
    sols = sp.solve(sp.Eq(F[-1], FLAT[-1]), current, simplify=False)
    if len(sols) != 2:
        raise NotImplementedError(f"{plant.name}: expected two current branches, got {sols}")
    sample = dict(nominal)
    sample[FLAT[-1]] = float(F[-1].subs(nominal))
    gap_F = plant.gap.subs(lower)
    inverse = {}
    for s in sols:
        sign = 1 if float(s.subs(sample)) > 0 else -1
        expr = s.subs(lower)
        expr = simplify_rational(expr / gap_F) * sp.Abs(gap_F)
        inverse[sign] = sp.Matrix(list(FLAT[:-1]) + [expr])
    if set(inverse) != {1, -1}:
        raise NotImplementedError(f"{plant.name}: could not tell the current branches apart")
    # W: F_n minus its value at zero current, signed so that W >= 0 where a real current exists
    at_zero = F[-1].subs(current, 0).subs(lower)
    dsq = sp.diff(F[-1], current).subs(nominal) / (2 * nominal[current])
    W = FLAT[-1] - at_zero if float(dsq) > 0 else at_zero - FLAT[-1]
    return PlantDerivation(plant, FLAT, flat_map, h, p, W, inverse[1], inverse[-1])
