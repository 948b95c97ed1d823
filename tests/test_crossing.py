"""The regular form of the closed loop at the zero gap (maglev_sym/symbolic/regular_form.py).

Proved with SymPy on both plants: the closed loop in (x1, x2, k), k = x3 / G, equals
the original (x1, x2, x3) loop off the singular set (k' computed here independently,
as the gradient of x3 / G along the original vector field), and divides by G in one
term only, whose coefficient is L_c / L - 1.

Mutants killed: dropping the gap's own derivative from k' (k' = x3' / G: the
``-k x2 G'/G`` term; the equality test fails), the controller's L used for the plant's
(or the reverse: the singular term then does not vanish at L_c = L), a flat
coordinate F3 left in x3 / G (not free of 1/G).
"""

from __future__ import annotations

import pytest
import sympy as sp

from maglev_sym.plants import get_plant
from maglev_sym.symbolic.flatness import derive
from maglev_sym.symbolic.regular_form import regularised_closed_loop

PLANTS = ["beam_balance", "levitated_ball"]


@pytest.fixture(scope="module", params=PLANTS)
def reg(request):
    return regularised_closed_loop(request.param)


def _kdot_from_x(reg):
    """k' = grad(x_n / G) . f(x, (w - h_c) / p_c), in x (not the module's formula)."""
    pl = reg.plant
    xs = sp.Matrix(pl.state_symbols)
    kx = pl.state_symbols[pl.current_index] / pl.gap
    return (sp.Matrix([kx]).jacobian(xs) * sp.Matrix(reg.original))[0, 0]


def _no_division_by_gap(expr, G) -> bool:
    S = sp.Symbol("S_gap")
    e = sp.together(expr.subs(G, S))
    _, den = sp.fraction(e)
    return not den.has(S)


def test_regular_form_equals_the_original_off_the_singular_set(reg):
    pl = reg.plant
    ic, xc, G = pl.current_index, pl.state_symbols[pl.current_index], pl.gap
    back = {reg.k: xc / G}
    for i in range(pl.n):
        want = _kdot_from_x(reg) if i == ic else reg.original[i]
        assert sp.simplify(reg.rhs[i].subs(back) - want) == 0, i


def test_regular_form_numerically_at_random_points(reg):
    """The same, at 20 points off the singular set (a check of the symbolic proof)."""
    import random

    pl = reg.plant
    rnd = random.Random(7)
    ic, xc, G = pl.current_index, pl.state_symbols[pl.current_index], pl.gap
    kdot = _kdot_from_x(reg)
    syms = sorted((reg.rhs[ic].free_symbols | kdot.free_symbols) - {reg.k}, key=str)
    for _ in range(20):
        val = {s: rnd.uniform(0.2, 1.5) for s in syms}
        val[xc] = rnd.uniform(-3, 3)
        kv = float((xc / G).subs(val))
        got = float(reg.rhs[ic].subs({**val, reg.k: kv}))
        want = float(kdot.subs(val))
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9)


def test_no_division_by_the_gap_when_the_inductance_is_exact(reg):
    """At L_c = L (nominal model or any mismatch leaving L exact) k' is analytic at G = 0."""
    L = next(s for s in reg.plant.params.symbols if s.name == "L")
    Lc = next(s for s in reg.ctrl_params if s.name == "L_c")
    for e in reg.rhs:
        assert _no_division_by_gap(sp.simplify(e.subs(Lc, L)), reg.plant.gap)
    # ... and the closed loop's flat coordinates are finite in k
    for F in reg.flat:
        assert _no_division_by_gap(F, reg.plant.gap)


def test_the_one_singular_term_is_the_inductance_mismatch(reg):
    """k' divides by G only in k x2 (G'/G)(L_c/L - 1): a true singularity if L_c != L."""
    pl = reg.plant
    L = next(s for s in pl.params.symbols if s.name == "L")
    Lc = next(s for s in reg.ctrl_params if s.name == "L_c")
    x1, x2 = pl.state_symbols[0], pl.state_symbols[1]
    dG = sp.diff(pl.gap, x1)
    assert sp.simplify(reg.singular - reg.k * x2 * dG / pl.gap * (Lc / L - 1)) == 0
    assert reg.singular.subs(Lc, L) == 0
    rest = sp.simplify(reg.rhs[pl.current_index] - reg.singular)
    assert _no_division_by_gap(rest, pl.gap)


def test_the_zero_current_is_k_zero():
    """p_c = 2 a1_c k / (L_c G) on the beam: k = 0 iff p = 0 off the gap (so the
    zero-current monitor is a change of sign of k, not of x3 alone)."""
    pl = get_plant("beam_balance")
    reg = regularised_closed_loop(pl)
    p = derive(pl).p_state
    pk = sp.simplify(reg.to_k(p))
    assert sp.simplify(pk * pl.gap).has(reg.k) and sp.simplify(pk.subs(reg.k, 0)) == 0
