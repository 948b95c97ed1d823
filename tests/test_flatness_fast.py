"""The derivation's fast simplification returns what ``sp.simplify`` returns (issue 12).

``derive`` simplifies h, p and the inverse with :func:`simplify_rational` (``sp.simplify``
with sin(x1), cos(x1)... held as symbols: no trigonometric passes, 1.3 s less on the beam
balance's h) and solves for the current without ``solve``'s own simplification.  The
generated C is a function of these expressions' trees, so here each is compared, as a tree
(``srepr``), with the one the generic calls give on every registered plant.
"""

from __future__ import annotations

import pytest
import sympy as sp

from maglev_sym.plants import get_plant, plants
from maglev_sym.symbolic.flatness import derive, lie_derivative, simplify_rational


def _lie_pieces(plant):
    """(F_n, h, p) before simplification, as ``derive`` builds them."""
    X, f, u = plant.STATE, plant.vector_field(), plant.u
    F = [plant.flat_output]
    for _ in range(plant.n - 1):
        F.append(lie_derivative(F[-1], f, X))
    Fn = sp.expand(F[-1])
    return Fn, lie_derivative(Fn, f.subs(u, 0), X), lie_derivative(Fn, f.diff(u), X)


@pytest.mark.parametrize("name", list(plants()))
def test_h_and_p_are_the_generic_simplify(name):
    """Kills: simplify_rational returning ``together``/``cancel`` (a different tree of the same
    h, caught on the beam balance: a sign left inside a factor), dropping a trigonometric
    atom on the way back, or derive using an unsimplified h or p."""
    plant = get_plant(name)
    _, h, p = _lie_pieces(plant)
    d = derive(plant)
    assert sp.srepr(d.h_state) == sp.srepr(sp.simplify(h))
    assert sp.srepr(d.p_state) == sp.srepr(sp.simplify(p))
    assert not d.h_state.has(sp.Dummy)


@pytest.mark.parametrize("name", list(plants()))
def test_inverse_is_the_generic_solve_and_simplify(name):
    """Kills: ``simplify=False`` in the solve giving another branch form, the branches
    swapped, or the |gap| factor lost."""
    plant = get_plant(name)
    Fn, _, _ = _lie_pieces(plant)
    d = derive(plant)
    X, FLAT = plant.STATE, d.FLAT
    lower = dict(zip(X[:-1], FLAT[:-1]))
    gap = plant.gap.subs(lower)
    sample = _nominal(plant)
    sample[FLAT[-1]] = float(Fn.subs(sample))
    want = {}
    for s in sp.solve(sp.Eq(Fn, FLAT[-1]), X[-1]):
        sign = 1 if float(s.subs(sample)) > 0 else -1
        want[sign] = sp.simplify(s.subs(lower) / gap) * sp.Abs(gap)
    assert sp.srepr(d.inverse_plus[-1]) == sp.srepr(want[1])
    assert sp.srepr(d.inverse_minus[-1]) == sp.srepr(want[-1])


def _nominal(plant):
    subs = {f.symbol: f.default for f in plant.params.fields}
    subs.update({f.symbol: f.default for f in plant.state})
    return subs


def test_simplify_rational_keeps_trigonometric_atoms_and_nesting():
    """Kills: the held symbols leaking into the result, or an inner atom (cos inside sin)
    replaced separately so that the outer one is not restored."""
    x, a = sp.symbols("x a", real=True)
    e = (a * sp.sin(sp.cos(x)) ** 2 + a * sp.cos(x)) / (a * sp.sin(sp.cos(x)))
    got = simplify_rational(e)
    assert not got.has(sp.Dummy)
    assert sp.simplify(got - e) == 0
    assert simplify_rational((a ** 2 - 1) / (a - 1)) == a + 1  # no trigonometric atom
