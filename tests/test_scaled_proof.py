"""Symbolic and numerical checks of docs/SCALED_CONTROLLER.md (the omega-scaled proof)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from maglev_sym.paper import names
from maglev_sym.paper import printed as paper

K, alpha, beta, omega = names.NESTED_GAIN_SYMBOLS
e1, e2, e3, v = sp.symbols("e1 e2 e3 v", real=True)
E = sp.Matrix([e1, e2, e3])
T = names.T_MATRIX


def test_scaled_errors_obey_the_papers_chain_in_time_s():
    D = sp.diag(1, 1 / omega, 1 / omega**2)
    edot_t = sp.Matrix([e2, e3, v])  # chain (12) in real time
    et = D * E
    detilde_ds = D * edot_t / omega
    assert sp.simplify(detilde_ds - sp.Matrix([et[1], et[2], v / omega**3])) == sp.zeros(3, 1)


def test_omega_one_is_exactly_equation_16():
    q = sp.Matrix([paper.q1, paper.q2, paper.q3])
    assert sp.simplify(names.nested_virtual_input(q).subs(omega, 1) - paper.eq16_v()) == 0


def _unsaturated_v():
    q = names.scaled_coordinates(E)
    return sp.expand(omega**3 * (-q[2] - (q[1] + q[0])))


def test_unsaturated_closed_loop_has_triple_pole_at_minus_omega():
    v_lin = _unsaturated_v()
    assert sp.expand(v_lin - (-omega**3 * e1 - 3 * omega**2 * e2 - 3 * omega * e3)) == 0
    A = sp.Matrix([[0, 1, 0], [0, 0, 1], [sp.diff(v_lin, s) for s in (e1, e2, e3)]])
    lam = sp.Symbol("lam")
    assert sp.factor(A.charpoly(lam).as_expr()) == (lam + omega) ** 3


def test_lyapunov_derivative_is_minus_omega_qMq_and_M_is_positive_definite():
    v_lin = _unsaturated_v()
    q = names.scaled_coordinates(E)
    qdot = names.scaled_coordinates(sp.Matrix([e2, e3, v_lin]))
    Vdot = sp.expand((q.T * qdot)[0, 0])
    M = paper.eq32_M()
    assert sp.simplify(Vdot + omega * (q.T * M * q)[0, 0]) == 0
    assert sorted(M.eigenvals()) == [sp.Rational(1, 2), 2]
    assert all(ev > 0 for ev in M.eigenvals())


def test_bound_on_the_correction():
    """|v + omega e3| <= omega^3 alpha K for any state (outer saturation bound)."""
    rng = np.random.default_rng(3)
    q = names.scaled_coordinates(E)
    vexpr = names.nested_virtual_input(q)
    f = sp.lambdify([e1, e2, e3, K, alpha, beta, omega], vexpr + omega * e3, "numpy")
    n = 20000
    Kv, bv, wv = rng.uniform(0.2, 3, n), rng.uniform(0.1, 2, n), rng.uniform(0.3, 6, n)
    av = 2 * bv / Kv * rng.uniform(1, 3, n)
    val = f(*(rng.normal(0, 20, (3, n))), Kv, av, bv, wv)
    assert np.all(np.abs(val) <= wv**3 * av * Kv * (1 + 1e-12))
    assert np.max(np.abs(val) / (wv**3 * av * Kv)) > 0.999  # the bound is attained


def test_chain_converges_and_unsaturated_set_is_invariant_even_with_equality():
    """q-chain (14)+(16) in s, alpha K = 2 beta (the paper's gains), large initial states."""
    Kv, av, bv = 1.0, 3.0, 1.5

    def sat(x, m):
        return np.clip(x, -m, m)

    def rhs(_s, q):
        vv = -q[2] - Kv * sat((q[1] + sat(q[0], bv)) / Kv, av)
        return [q[1] + q[2] + vv, q[2] + vv, vv]

    rng = np.random.default_rng(11)
    # a saturated phase lets q1 grow by ~ q2(0)^2 / (2 alpha K), which then decays only at
    # rate beta: convergence from large states is slow, hence the long horizon
    for q0 in rng.normal(0, 10, (30, 3)):
        sol = solve_ivp(rhs, (0, 250), q0, rtol=1e-10, atol=1e-12, max_step=0.1)
        s = sol.y[1] + sat(sol.y[0], bv)
        inside = np.abs(s) <= av * Kv + 1e-9
        first = int(np.argmax(inside))
        assert inside.any() and inside[first:].all()
        assert np.linalg.norm(sol.y[:, -1]) < 1e-6 * max(1.0, np.linalg.norm(q0))
