"""The gain rule of super_twisting (docs/SUPER_TWISTING.md), checked symbolically.

With zeta = (|sigma|^(1/2) sign(sigma), z + d) the perturbed super-twisting loop
sigma' = -k1 |sigma|^(1/2) sign(sigma) + z + d, z' = -k2 sign(sigma), |d'| <= L is
zeta' = (A zeta + B |zeta1| rho) / |zeta1| with |rho| <= L, and for Moreno and Osorio's
V = zeta^T P zeta

    |zeta1| V' = -zeta^T R(rho~) zeta,   R(rho) = k1 M - rho N,   |rho~| <= L.

Checked here: A^T P + P A = -k1 M; P > 0 and M > 0 for k1, k2 > 0; det R(rho) =
2 k1^2 (k2 - rho - 2 rho^2 / k1^2), so R(rho) > 0 on [-L, L] iff k2 > L + 2 L^2 / k1^2;
the rule k1 = 2 sqrt(L), k2 = 2 L leaves the margin L / 2; the rule's loop is the same
for every bandwidth after sigma = phi S, z = phi omega Z, t = T / omega; and on the
derived law sigma' = w exactly (the surface has relative degree one).
"""

from __future__ import annotations

import sympy as sp

from maglev_sym.controllers import super_twisting as st
from maglev_sym.symbolic.flatness import derive

k1, k2 = st.k1, st.k2
L, rho = sp.Symbol("L", positive=True), sp.Symbol("rho", real=True)
A = sp.Matrix([[-k1 / 2, sp.Rational(1, 2)], [-k2, 0]])
B = sp.Matrix([0, 1])
M = sp.Matrix([[2 * k2 + k1**2, -k1], [-k1, 1]])
P = st.P_MATRIX


def _R(r):
    """k1 M - r N with zeta^T r N zeta = 2 r zeta1 (B^T P zeta) (the perturbation term)."""
    z1, z2 = sp.symbols("z1 z2", real=True)
    zeta = sp.Matrix([z1, z2])
    term = sp.expand(2 * r * z1 * (B.T * P * zeta)[0])
    N = sp.Matrix([[term.coeff(z1, 2), term.coeff(z1, 1).coeff(z2, 1) / 2],
                   [term.coeff(z1, 1).coeff(z2, 1) / 2, term.coeff(z2, 2)]]) / r
    return k1 * M - r * N


def test_unperturbed_derivative_is_minus_k1_M():
    """A^T P + P A = -k1 M (kills a wrong P, e.g. 4 k2 - k1^2 in its corner)."""
    assert sp.simplify(A.T * P + P * A + k1 * M) == sp.zeros(2, 2)


def test_P_and_M_are_positive_definite_for_positive_gains():
    for X in (P, M):
        assert sp.ask(sp.Q.positive(X[0, 0]))
        assert sp.simplify(X.det()).is_positive


def test_perturbed_determinant_gives_the_condition():
    """det R(rho) = 2 k1^2 (k2 - rho - 2 rho^2 / k1^2); R22 = k1 > 0: R > 0 on [-L, L]
    iff both ends are, and rho = +L is the binding one (kills k2 > L alone)."""
    R = _R(rho)
    assert sp.simplify(R.det() - 2 * k1**2 * (k2 - rho - 2 * rho**2 / k1**2)) == 0
    assert R[1, 1] == k1
    gap = sp.simplify(R.det().subs(rho, -L) - R.det().subs(rho, L))
    assert sp.simplify(gap - 4 * k1**2 * L) == 0  # -L always has more room
    # concave in rho: positive at both ends means positive in between
    assert sp.diff(R.det(), rho, 2) == -8


def test_the_rule_leaves_margin_L_over_2():
    rule = {k1: 2 * sp.sqrt(L), k2: 2 * L}
    assert sp.simplify((k2 - L - 2 * L**2 / k1**2).subs(rule) - L / 2) == 0
    assert sp.simplify(_R(L).det().subs(rule)).is_positive


def test_the_rule_loop_is_the_same_for_every_bandwidth():
    """sigma = phi S, z = phi omega Z, t = T / omega, L = phi omega^2 with the rule's gains:
    S_T = -2 |S|^(1/2) sign S + Z and Z_T = -2 sign S, free of omega and phi."""
    S, Z = sp.symbols("S Z", real=True)
    phi, w = sp.symbols("phi omega", positive=True)
    Lb = phi * w**2
    g = {k1: 2 * sp.sqrt(Lb), k2: 2 * Lb}
    sigma_dot = (-k1 * sp.sqrt(sp.Abs(phi * S)) * sp.sign(S) + phi * w * Z).subs(g)
    z_dot = (-k2 * sp.sign(S)).subs(g)
    S_T = sp.simplify(sigma_dot / (phi * w))
    Z_T = sp.simplify(z_dot / (phi * w**2))
    assert sp.simplify(S_T - (-2 * sp.sqrt(sp.Abs(S)) * sp.sign(S) + Z)) == 0
    assert sp.simplify(Z_T + 2 * sp.sign(S)) == 0
    # and the declared rule is that one: L = beta omega^4 = (beta omega^2) omega^2
    k1v, k2v, l1, l2 = st.gains_for_bandwidth(3.0, 0.7)
    assert abs(k2v - 2 * 0.7 * 3.0**4) < 1e-12 and abs(k1v**2 - 4 * 0.7 * 3.0**4) < 1e-9
    assert (l1, l2) == (9.0, 6.0)


def test_on_the_derived_law_sigma_dot_is_w():
    """On the exact closed loop of the beam balance sigma' = w (kills a law that leaves
    -lambda2 e3 - lambda1 e2 out of v, or uses the wrong surface coefficients)."""
    from maglev_sym.plants import default_plant

    d = derive(default_plant())
    law = st.CONTROLLER.derive(d)
    out = st.sliding_surface(d, law)
    assert sp.simplify(sp.expand(out["sigma_dot"] - law.parts["w"])) == 0
