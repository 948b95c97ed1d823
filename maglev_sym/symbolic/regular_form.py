"""The closed loop near the removable singularity of the zero gap, in a regular form.

On the plants here the magnetic force is ``a1 (x3 / G)^2`` with G the gap function
(``sin x1`` for the beam balance, ``x1`` for the levitated ball): in the state
``(x1, x2, x3)`` every term of the closed loop divides by G, and at the crossing of
G = 0 (docs/REPRODUCTION.md, "Crossing x1 = 0") the current and the gap vanish
together, so the fixed-step integration meets 0/0 and its result depends on dt.

In the coordinates ``(x1, x2, k)`` with ``k = x3 / G`` (the current per unit gap,
finite along the crossing) the linearizing loop ``u = (w - h_c) / p_c`` (every
registered controller: w the controller's virtual jerk, computed from the flat
coordinates F, which are finite in k) reads

    x1' = x2,   x2' = a1 k^2 - (gravity),
    k'  = L_c (w - h_c^reg) / (2 a1_c k L) - R k / L + k x2 (G'/G) (L_c / L - 1)

(:func:`regularised_closed_loop`): G cancels from every term but the last, whose
coefficient ``L_c / L - 1`` vanishes when the controller's inductance equals the
plant's (the nominal model, and every mismatch that leaves L exact).  There the
closed loop is analytic at G = 0 and a crossing is a regular point; with L_c != L it
is a true singularity (k x2 cot x1 is unbounded at the crossing unless k x2 -> 0).
The zero current is k = 0 (p_c = 0): its sign changes iff p's does, whatever G does.

This module derives the form with SymPy; ``tests/test_crossing.py`` proves it equal to
the original closed loop off the singular set and free of 1/G at L_c = L.  The
continuous-time simulator integrates this form (its stages derived per controller by
:mod:`maglev_sym.codegen.simulator.stages`; docs/C_CONTRACT.md, "What is not covered":
a removable crossing passes, a singular one stops with zero_air_gap).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from ..plants import get_plant
from .flatness import derive

__all__ = ["Regularised", "regularised_closed_loop"]


@dataclass(frozen=True)
class Regularised:
    """The closed loop in ``(x1, ..., k)``, ``k = x_n / G`` (x_n the current).

    ``k``, ``w``: the symbols of k and of the controller's virtual jerk; ``plant_params``,
    ``ctrl_params``: the plant's parameter symbols and the controller's model copies;
    ``rhs``: the regularised right-hand side (a list, in the plant's state order with k
    for the current); ``original``: the right-hand side of the original loop in x, with
    ``u = (w - h_c) / p_c``; ``flat``: the flat coordinates F in k (controller's
    parameters); ``u``: the (unclipped) input in k; ``singular``: the term of k' that
    still divides by G (its coefficient vanishes at L_c = L).
    """

    plant: object
    k: sp.Symbol
    w: sp.Symbol
    ctrl_params: tuple
    rhs: list
    original: list
    flat: list
    u: sp.Expr
    singular: sp.Expr

    def to_k(self, expr: sp.Expr) -> sp.Expr:
        """``expr(x)`` with the current replaced by ``k G(x)``."""
        pl = self.plant
        return expr.subs(pl.state_symbols[pl.current_index], self.k * pl.gap)


def _ctrl_symbols(plant) -> tuple:
    return tuple(sp.Symbol(f"{s.name}_c", positive=True) for s in plant.params.symbols)


@cache
def regularised_closed_loop(plant=None) -> Regularised:
    """Derive the closed loop of a linearizing controller in ``(x1, ..., k)``.

    Parameters
    ----------
    plant : str or Plant, optional
        A registered plant (default: the beam balance).

    Returns
    -------
    Regularised
        The regular form, the original it equals off the singular set, and the one term
        that stays singular under a mismatch of the inductance.
    """
    pl = get_plant(plant)
    d = derive(pl)
    xs, ic = pl.state_symbols, pl.current_index
    xc, G = xs[ic], pl.gap
    k, w = sp.Symbol("k", real=True), sp.Symbol("w", real=True)
    cs = _ctrl_symbols(pl)
    cp = dict(zip(pl.params.symbols, cs))
    h_c, p_c = d.h_state.subs(cp), d.p_state.subs(cp)
    f = pl.vector_field()
    u_x = (w - h_c) / p_c
    original = list(f.subs(pl.u, u_x))

    def to_k(e):
        return sp.expand(e.subs(xc, k * G))

    # the current's derivative in k: k' = x_n' / G - k G' / G, G' = dG/dt along x
    Gdot = sum(sp.diff(G, xs[i]) * f[i] for i in range(pl.n) if i != ic)
    kdot = sp.expand(sp.cancel(sp.together(to_k((original[ic] - xc * Gdot / G) / G))))
    rhs = [sp.simplify(to_k(original[i])) if i != ic else kdot for i in range(pl.n)]
    # the term of k' still divided by G (beam: cot x1 = cos x1 / sin x1)
    sing = sp.Add(*[t for t in sp.Add.make_args(kdot) if _divides_by(t, G)])
    flat = [sp.simplify(to_k(F.subs(cp))) for F in d.flat_map]
    return Regularised(pl, k, w, cs, rhs, original, flat, sp.simplify(to_k(u_x)),
                       sp.factor(sing))


def _divides_by(term: sp.Expr, G: sp.Expr) -> bool:
    """True if ``term`` (a product) has G in its denominator."""
    return any(b == G and e.is_negative for b, e in
               (f.as_base_exp() for f in sp.Mul.make_args(term)))
