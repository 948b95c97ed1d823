"""Symbolic and numerical checks of docs/NESTED_INTEGRAL.md (the integral-action proof)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from maglev_sym.controllers import get_controller
from maglev_sym.controllers import nested_integral as ni

K, alpha, beta, gamma, omega = ni.GAINS.symbols
z, e1, e2, e3, w, d = sp.symbols("z e1 e2 e3 w d", real=True)
E = sp.Matrix([e1, e2, e3])
Y = sp.Matrix(sp.symbols("y1:5", real=True))


def _y_of_chain(state):
    return ni.coordinates(state[0], sp.Matrix(state[1:]))


def test_step0_the_scaled_chain_is_four_integrators_in_time_s():
    """zeta = (omega z, e1, e2/omega, e3/omega^2): d zeta / ds = (zeta2, zeta3, zeta4, v/omega^3)."""
    v = sp.Symbol("v", real=True)
    zeta = ni.scaled_chain(z, E)
    dzeta_ds = ni.scaled_chain(e1, sp.Matrix([e2, e3, v])) / omega  # z' = e1, e' = (e2, e3, v)
    assert sp.simplify(dzeta_ds - sp.Matrix([zeta[1], zeta[2], zeta[3], v / omega**3])) == \
        sp.zeros(4, 1)


def test_step0_teel_coordinates_obey_the_feedforward_chain():
    """y = T4 zeta: dy/ds = (y2 + y3 + y4 + w, y3 + y4 + w, y4 + w, w) for the chain in s."""
    zeta = sp.Matrix(sp.symbols("c1:5", real=True))
    y = ni.T4 * zeta
    dy = ni.T4 * sp.Matrix([zeta[1], zeta[2], zeta[3], w])
    expect = sp.Matrix([y[1] + y[2] + y[3] + w, y[2] + y[3] + w, y[3] + w, w])
    assert sp.expand(dy - expect) == sp.zeros(4, 1)


def _closed_chain(y):
    """dy/ds of the feedforward chain with the controller's w = v / omega^3."""
    wv = ni.virtual_input(y) / omega**3
    return sp.Matrix([y[1] + y[2] + y[3] + wv, y[2] + y[3] + wv, y[3] + wv, wv])


def test_the_law_cancels_y4_and_leaves_the_nested_saturations():
    s1, s2, s3 = ni.saturations(Y)
    expect = sp.Matrix([Y[1] + Y[2] - s3, Y[2] - s3, -s3, -Y[3] - s3])
    assert sp.simplify(_closed_chain(Y) - expect) == sp.zeros(4, 1)


def _unsat(expr):
    """expr with every saturation inactive (Min/Max replaced by their argument)."""
    return expr.replace(lambda a: isinstance(a, (sp.Min, sp.Max)),
                        lambda a: next(x for x in a.args if x.free_symbols & set(Y) or
                                       x.free_symbols & {z, e1, e2, e3}))


def test_steps_2_to_4_each_saturation_switched_off_gives_the_next_step():
    s1, s2, s3 = ni.saturations(Y)
    # outer off: s3 = y3 + s2 -> dy1/ds = y2 - s2, dy2/ds = -s2, dy3/ds = -y3 - s2
    dy = (_closed_chain(Y) + sp.Matrix([s3, s3, s3, s3])).subs(Y[3], 0) \
        - sp.Matrix([Y[2] + s2] * 4)
    assert sp.simplify(dy[:3, 0] - sp.Matrix([Y[1] - s2, -s2, -Y[2] - s2])) == sp.zeros(3, 1)
    # middle off too: s2 = y2 + s1 -> dy1/ds = -s1 = -sat_gamma(y1)
    assert sp.simplify((Y[1] - s2).subs(s2, Y[1] + s1) + s1) == 0


def test_step5_unsaturated_closed_loop_has_four_poles_at_minus_omega():
    v = ni.virtual_input(ni.coordinates(z, E))
    v_lin = sp.expand(_unsat(v))
    assert sp.expand(v_lin - (-omega**4 * z - 4 * omega**3 * e1 - 6 * omega**2 * e2
                              - 4 * omega * e3)) == 0
    X = [z, e1, e2, e3]
    A = sp.Matrix([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [sp.diff(v_lin, s) for s in X]])
    lam = sp.Symbol("lam")
    assert sp.factor(A.charpoly(lam).as_expr()) == (lam + omega) ** 4


def test_step5_V_decreases_with_M_positive_definite():
    dy = sp.expand(_unsat(_closed_chain(Y)))
    L = sp.Matrix(4, 4, lambda i, j: 1 if j <= i else 0)
    assert sp.expand(dy + L * Y) == sp.zeros(4, 1)  # dy/ds = -L y
    M = (sp.eye(4) + sp.ones(4, 4)) / 2
    assert sp.expand((Y.T * dy)[0, 0] + (Y.T * M * Y)[0, 0]) == 0
    assert sorted(M.eigenvals().items()) == [(sp.Rational(1, 2), 3), (sp.Rational(5, 2), 1)]


def test_a_constant_jerk_disturbance_leaves_no_steady_error():
    """e3' = v + d: e1 = s d / (s + omega)^4 (zero DC gain); without the integrator
    (the nested controller (16), scaled) e1 = d / (s + omega)^3."""
    s = sp.Symbol("s")
    v_lin = -omega**4 * z - 4 * omega**3 * e1 - 6 * omega**2 * e2 - 4 * omega * e3
    Es = sp.Symbol("Es")  # Laplace transform of e1 (zero initial state)
    eq = sp.Eq(s**3 * Es, v_lin.subs({z: Es / s, e1: Es, e2: s * Es, e3: s**2 * Es}) + d)
    G = sp.solve(eq, Es)[0] / d
    assert sp.simplify(G - s / (s + omega) ** 4) == 0
    assert sp.limit(G, s, 0) == 0
    v3 = -omega**3 * e1 - 3 * omega**2 * e2 - 3 * omega * e3
    G3 = sp.solve(sp.Eq(s**3 * Es, v3.subs({e1: Es, e2: s * Es, e3: s**2 * Es}) + d), Es)[0] / d
    assert sp.limit(G3, s, 0) == 1 / omega**3


def _num_sats(y, g):
    Kv, av, bv, gv = g
    s1 = np.clip(y[0], -gv, gv)
    s2 = np.clip(y[1] + s1, -bv, bv)
    return s1, s2, Kv * np.clip((y[2] + s2) / Kv, -av, av)


def test_steps_2_3_the_decrease_bounds_hold_for_any_inner_values():
    """dV3/ds = -y3 s3 <= -|y3| min(alpha K, |y3| - beta) for |y3| > beta, whatever y1, y2;
    likewise dV2/ds = -y2 s2 <= -|y2| min(beta, |y2| - gamma) once s3 = y3 + s2."""
    rng = np.random.default_rng(5)
    n = 20000
    gv = rng.uniform(0.05, 2, n)
    bv = 2 * gv * rng.uniform(1.0001, 3, n)
    Kv = rng.uniform(0.2, 4, n)
    av = 2 * bv / Kv * rng.uniform(1.0001, 3, n)
    y = rng.normal(0, 5, (4, n)) * bv
    s1, s2, s3 = _num_sats(y, (Kv, av, bv, gv))
    big3 = np.abs(y[2]) > bv
    assert np.all((-y[2] * s3)[big3] <= -np.abs(y[2][big3]) * np.minimum(
        (av * Kv)[big3], np.abs(y[2][big3]) - bv[big3]) * (1 - 1e-12))
    big2 = np.abs(y[1]) > gv
    assert np.all((-y[1] * s2)[big2] <= -np.abs(y[1][big2]) * np.minimum(
        bv[big2], np.abs(y[1][big2]) - gv[big2]) * (1 - 1e-12))
    # the switch-off margins: |y3| <= beta + eps3 leaves the outer saturation off, etc.
    eps3, eps2 = (av * Kv - 2 * bv) / 2, (bv - 2 * gv) / 2
    y3 = rng.uniform(-1, 1, n) * (bv + eps3)
    assert np.all(np.abs(y3 + s2) <= av * Kv)
    y2 = rng.uniform(-1, 1, n) * (gv + eps2)
    assert np.all(np.abs(y2 + s1) <= bv)


def test_the_chain_converges_from_large_states_with_the_default_gains():
    g = get_controller("nested_integral").gains_dataclass()
    gains = (g.K, g.alpha, g.beta, g.gamma)

    def rhs(_s, y):
        s1, s2, s3 = _num_sats(y, gains)
        return [y[1] + y[2] - s3, y[2] - s3, -s3, -y[3] - s3]

    rng = np.random.default_rng(2)
    # each saturated phase lets the next inner coordinate grow (y2 by ~ y3^2 / (2 alpha K),
    # y1 by ~ y2^2 / (2 beta)) and the inner phase lowers y1 at the rate gamma only
    # (docs/NESTED_INTEGRAL.md, "How fast"): moderate states, a long horizon in s
    for y0 in rng.normal(0, 3, (20, 4)):
        sol = solve_ivp(rhs, (0, 3000), y0, rtol=1e-9, atol=1e-12)
        assert np.max(np.abs(sol.y[:, -1])) < 1e-6, y0


@pytest.mark.parametrize("change", [{"alpha": 2.4}, {"gamma": 0.6}])
def test_the_gains_refuse_the_boundary_of_the_level_conditions(change):
    """alpha K > 2 beta and beta > 2 gamma are strict (defaults K = 1, beta = 1.2,
    gamma = 0.5: alpha = 2.4 and gamma = 0.6 are on the boundary)."""
    cls = get_controller("nested_integral").gains_dataclass
    with pytest.raises(ValueError):
        cls().replace(**change)
    cls().replace(**{k: v * 1.01 if k == "alpha" else v * 0.99 for k, v in change.items()})
