"""The symbolic derivation (model.py, flatness.py): flatness identities, inverse map,
input gain, equilibrium.

Symbolic checks use ``sympy.simplify(lhs - rhs) == 0``.  Numeric checks evaluate at
seeded random admissible points (plant parameters varied by factors 0.5..2 around
Section 4) and compare with formulas written out in the test, never with a second
evaluation of the same package function.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sampling import PAPER_PLANT, flat_F, plants, signed, states
from sampling import alpha1 as alpha1_num
from sampling import alpha2 as alpha2_num
from tolerances import NUMERIC_RTOL, relative_error

from maglev_sym.paper import names as flatness
from maglev_sym.paper import names as model
from maglev_sym.paper.names import PLANT_SYMBOLS, STATE, L, R, u, x1, x2, x3
from maglev_sym.plants import plants as registered_plants
from maglev_sym.symbolic.flatness import derive

F1, F2, F3 = flatness.F1s, flatness.F2s, flatness.F3s
# alpha1, alpha2 as defined after (2), written here independently of model.py
A1 = model.Ce / (model.J * model.l**2)
A2 = model.m * model.g * model.r / model.J


def _zero(expr) -> bool:
    return sp.simplify(expr) == 0


def _fn(expr, args):
    return sp.lambdify(args, expr, modules="numpy")


def _env_args(x_or_F, plant):
    return [x_or_F[:, 0], x_or_F[:, 1], x_or_F[:, 2], *plant.T]


@pytest.fixture(scope="module")
def derived():
    """The derived objects, computed once for the module."""
    return {
        "F": flatness.flat_map(),
        "f": model.vector_field(),
        "h": flatness.h_state(),
        "p": flatness.p_state(),
        "inv+": flatness.flat_inverse(1),
        "inv-": flatness.flat_inverse(-1),
        "h_flat": {b: flatness.h_flat(b) for b in (1, -1)},
        "p_flat": {b: flatness.p_flat(b) for b in (1, -1)},
    }


# --------------------------------------------------------------------------- symbolic
def test_vector_field_is_plant_1():
    """model.vector_field() is (1) as printed, transcribed here independently."""
    printed = sp.Matrix([
        x2,
        model.Ce / model.J * (x3 / (model.l * sp.sin(x1))) ** 2
        - model.m * model.g * model.r * sp.cos(x1) / model.J,
        u / L - R * x3 / L,
    ])
    assert all(_zero(a - b) for a, b in zip(model.vector_field(), printed))
    assert model.input_field() == sp.Matrix([0, 0, 1 / L])
    assert all(_zero(a) for a in model.drift() + model.input_field() * u - model.vector_field())


def test_flat_coordinates_are_2(derived):
    F = derived["F"]
    assert F[0] == x1 and F[1] == x2
    assert _zero(F[2] - (A1 * (x3 / sp.sin(x1)) ** 2 - A2 * sp.cos(x1)))
    assert not F[2].has(u)


def test_time_derivative_of_F_along_plant_is_chain_with_h_plus_p_u(derived):
    """dF/dt = J_F(x) f(x, u) = (F2, F3, h(x) + p(x) u) identically (eq. (4), (6))."""
    F, f, h, p = derived["F"], derived["f"], derived["h"], derived["p"]
    Fdot = F.jacobian(STATE) * f
    expected = sp.Matrix([F[1], F[2], h + p * u])
    residual = [sp.simplify(a - b) for a, b in zip(Fdot, expected)]
    assert residual == [0, 0, 0], residual
    # h and p are the u-free part and the u-coefficient: h does not contain u, p = dF3'/du
    assert not h.has(u) and not p.has(u)
    assert _zero(sp.diff(Fdot[2], u) - p)


def test_p_state_is_2_alpha1_x3_over_L_sin2(derived):
    p = derived["p"]
    assert _zero(p - 2 * A1 * x3 / (L * sp.sin(x1) ** 2))
    # p = 0 only at x3 = 0: as a function of x3 it is linear with a nonzero slope
    assert sp.solve(sp.Eq(p, 0), x3) == [0]
    slope = sp.diff(p, x3)
    assert not slope.has(x3)
    assert _zero(slope - 2 * A1 / (L * sp.sin(x1) ** 2))


def test_h_state_is_the_drift_part(derived):
    """h = L_{f0} F3 = -2 W (R/L + x2 cot x1) + alpha2 sin(x1) x2 with W = alpha1 x3^2/sin^2."""
    W = A1 * x3**2 / sp.sin(x1) ** 2
    assert _zero(derived["h"] - (-2 * W * (R / L + x2 * sp.cot(x1)) + A2 * sp.sin(x1) * x2))


@pytest.mark.parametrize("branch", [1, -1])
def test_forward_of_inverse_is_identity_symbolically(derived, branch):
    """F(x(F)) = F on the admissible set F3 + alpha2 cos F1 >= 0, for both branches."""
    F, inv = derived["F"], derived[f"inv{'+' if branch > 0 else '-'}"]
    FF = F.subs({x1: inv[0], x2: inv[1], x3: inv[2]}, simultaneous=True)
    assert [sp.simplify(a - b) for a, b in zip(FF, flatness.FLAT)] == [0, 0, 0]


@pytest.mark.parametrize("branch", [1, -1])
def test_inverse_of_forward_is_identity_symbolically(derived, branch):
    """x(F(x)) = x where sign(x3) = branch (x3 = branch * a, a > 0)."""
    F, inv = derived["F"], derived[f"inv{'+' if branch > 0 else '-'}"]
    a = sp.Symbol("a", positive=True)
    back = inv.subs({F1: F[0], F2: F[1], F3: F[2]}, simultaneous=True).subs(x3, branch * a)
    assert [sp.simplify(b - c) for b, c in zip(back, [x1, x2, branch * a])] == [0, 0, 0]


def test_inverse_branch_argument_is_validated():
    with pytest.raises(ValueError, match="branch"):
        flatness.flat_inverse(0)


def test_h_flat_matches_printed_7_and_p_flat_the_corrected_gain(derived):
    """h(F) equals (7) as printed; p(F) = 2 sqrt(alpha1) sqrt(F3 + alpha2 cos F1)/(L |sin F1|)
    (the printed (7) has alpha1 in the root: see test_paper_check)."""
    W = F3 + A2 * sp.cos(F1)
    printed_h = -2 * W * (R / L + F2 * sp.cot(F1)) + A2 * sp.sin(F1) * F2
    for b in (1, -1):
        assert _zero(derived["h_flat"][b] - printed_h)
        assert _zero(derived["p_flat"][b] - b * 2 * sp.sqrt(A1) * sp.sqrt(W) / (L * sp.Abs(sp.sin(F1))))


def test_singular_conditions():
    sc = flatness.singular_conditions()
    assert sc["zero_air_gap"] == sp.sin(x1)
    assert _zero(sc["zero_current"] - (F3 + A2 * sp.cos(F1)))
    assert _zero(flatness.magnetic_term() - (F3 + A2 * sp.cos(F1)))


def test_equilibrium_is_a_rest_point_symbolically():
    a = sp.Symbol("a", real=True)
    i_eq, u_eq = flatness.equilibrium(a)
    rhs = model.vector_field().subs({x1: a, x2: 0, x3: i_eq, u: u_eq})
    assert [sp.simplify(c) for c in rhs] == [0, 0, 0]


# --------------------------------------------------------------------------- numeric
@pytest.mark.parametrize("branch", [1, -1])
def test_inverse_forward_round_trip_numerically(derived, rng, branch):
    """x -> F(x) -> x at random admissible points with sign(x3) = branch (both signs of
    sin x1), and F -> x(F) -> F at random F with F3 + alpha2 cos F1 > 0."""
    n = 5000
    plant = plants(rng, n)
    x = states(rng, n)
    x[:, 2] = branch * np.abs(x[:, 2])
    syms_x = [x1, x2, x3, *PLANT_SYMBOLS]
    syms_F = [F1, F2, F3, *PLANT_SYMBOLS]
    inv = derived[f"inv{'+' if branch > 0 else '-'}"]
    fwd = _fn(list(derived["F"]), syms_x)
    bwd = _fn(list(inv), syms_F)
    F = np.column_stack(np.broadcast_arrays(*fwd(*_env_args(x, plant))))
    np.testing.assert_allclose(F, flat_F(x, plant), rtol=NUMERIC_RTOL)  # hand-written (2)
    xb = np.column_stack(np.broadcast_arrays(*bwd(*_env_args(F, plant))))
    assert relative_error(xb, x).max() <= NUMERIC_RTOL
    # the other branch maps back to the mirrored current: the branch does matter
    other = derived[f"inv{'-' if branch > 0 else '+'}"]
    xo = np.column_stack(np.broadcast_arrays(*_fn(list(other), syms_F)(*_env_args(F, plant))))
    assert relative_error(xo[:, 2], -x[:, 2]).max() <= NUMERIC_RTOL

    # F -> x -> F, with the magnetic term W = F3 + alpha2 cos F1 > 0 over six decades
    Fr = np.column_stack([signed(rng, n, 0.05, 1.4), rng.uniform(-3, 3, n), np.zeros(n)])
    W = 10.0 ** rng.uniform(-3, 3, n)
    Fr[:, 2] = W - alpha2_num(plant) * np.cos(Fr[:, 0])
    xr = np.column_stack(np.broadcast_arrays(*bwd(*_env_args(Fr, plant))))
    assert np.all(np.sign(xr[:, 2]) == branch)
    # the current is |sin F1| sqrt(W / alpha1), hand-written
    np.testing.assert_allclose(
        np.abs(xr[:, 2]), np.abs(np.sin(Fr[:, 0])) * np.sqrt(W / alpha1_num(plant)),
        rtol=NUMERIC_RTOL)
    FF = np.column_stack(np.broadcast_arrays(*fwd(*_env_args(xr, plant))))
    # F3 is recovered up to the cancellation W - alpha2 cos F1: scale by its terms
    scale = W + alpha2_num(plant)
    assert relative_error(FF, Fr, scale[:, None]).max() <= NUMERIC_RTOL


def test_p_nonzero_off_singular_set_numerically(derived, rng):
    """p(x) != 0 with sign(p) = sign(x3) wherever x3 != 0 and sin x1 != 0, down to
    |x3| = 1e-9 A and |sin x1| = 1e-5; p equals the hand-written 2 alpha1 x3/(L sin^2 x1)."""
    n = 5000
    plant = plants(rng, n)
    x = states(rng, n)
    x[: n // 2, 2] = signed(rng, n // 2, 1e-9, 1e-3)
    x[n // 4: n // 2, 0] = rng.choice([-1, 1], n // 4) * np.arcsin(
        10.0 ** rng.uniform(-5, -1, n // 4))
    p = np.broadcast_to(_fn(derived["p"], [x1, x2, x3, *PLANT_SYMBOLS])(*_env_args(x, plant)), n)
    assert np.all(p != 0)
    assert np.all(np.sign(p) == np.sign(x[:, 2]))
    hand = 2 * alpha1_num(plant) * x[:, 2] / (plant[:, 6] * np.sin(x[:, 0]) ** 2)
    assert relative_error(p, hand).max() <= NUMERIC_RTOL
    # and it vanishes exactly at zero current
    x0 = x.copy()
    x0[:, 2] = 0.0
    p0 = np.broadcast_to(_fn(derived["p"], [x1, x2, x3, *PLANT_SYMBOLS])(*_env_args(x0, plant)), n)
    assert np.all(p0 == 0)


@pytest.mark.parametrize("branch", [1, -1])
def test_h_and_p_in_flat_form_agree_with_state_form_under_the_inverse(derived, rng, branch):
    """h_flat(F(x)) = h_state(x) and p_flat(F(x)) = p_state(x) for sign(x3) = branch."""
    n = 4000
    plant = plants(rng, n)
    x = states(rng, n)
    x[:, 2] = branch * np.abs(x[:, 2])
    F = flat_F(x, plant)
    syms_x, syms_F = [x1, x2, x3, *PLANT_SYMBOLS], [F1, F2, F3, *PLANT_SYMBOLS]
    hs = _fn(derived["h"], syms_x)(*_env_args(x, plant))
    hf = _fn(derived["h_flat"][branch], syms_F)(*_env_args(F, plant))
    ps = _fn(derived["p"], syms_x)(*_env_args(x, plant))
    pf = _fn(derived["p_flat"][branch], syms_F)(*_env_args(F, plant))
    # h = -2 W (R/L + x2 cot x1) + alpha2 x2 sin x1: scale by the size of its terms
    W = alpha1_num(plant) * x[:, 2] ** 2 / np.sin(x[:, 0]) ** 2
    scale = (2 * W * (plant[:, 7] / plant[:, 6] + np.abs(x[:, 1] / np.tan(x[:, 0])))
             + alpha2_num(plant) * np.abs(x[:, 1]) + W + alpha2_num(plant))
    assert relative_error(hf, hs, scale).max() <= NUMERIC_RTOL
    assert relative_error(pf, ps).max() <= NUMERIC_RTOL


def test_equilibrium_numerically(rng):
    """Equilibrium (current, voltage) at angles with cos x1 > 0 gives x2' = 0 and x3' = 0
    in plant (1) (hand-written right-hand side); the paper's x1 = 0.4 needs about 5.47 A."""
    a = sp.Symbol("a", real=True)
    i_eq, u_eq = flatness.equilibrium(a)
    i_neg, _ = flatness.equilibrium(a, branch=-1)
    fi = _fn(i_eq, [a, *PLANT_SYMBOLS])
    fu = _fn(u_eq, [a, *PLANT_SYMBOLS])
    fn = _fn(i_neg, [a, *PLANT_SYMBOLS])
    n = 2000
    plant = plants(rng, n)
    ang = signed(rng, n, 0.02, 1.5)
    cur = fi(ang, *plant.T)
    volt = fu(ang, *plant.T)
    Ce, J, l, m, g, r, Lp, Rp = plant.T
    x2dot = Ce / J * (cur / (l * np.sin(ang))) ** 2 - m * g * r * np.cos(ang) / J
    x3dot = volt / Lp - Rp * cur / Lp
    gravity = m * g * r * np.cos(ang) / J
    assert np.all(cur > 0)
    assert np.max(np.abs(x2dot) / gravity) <= NUMERIC_RTOL
    assert np.max(np.abs(x3dot) / (Rp * cur / Lp)) <= NUMERIC_RTOL
    np.testing.assert_allclose(fn(ang, *plant.T), -cur, rtol=1e-15)
    paper = fi(0.4, *PAPER_PLANT)
    hand = np.sin(0.4) * np.sqrt(5.2974 / 0.02477025 * np.cos(0.4))
    assert paper == pytest.approx(hand, rel=1e-12)
    assert paper == pytest.approx(5.4655, abs=1e-4)


@pytest.mark.parametrize("name", sorted(registered_plants()))
@pytest.mark.parametrize("branch", [1, -1])
def test_each_plants_branch_has_the_current_sign_it_is_named_for(name, branch):
    """At every registered plant's nominal point, the inverse named +1 gives back the
    state with its positive current and the one named -1 the mirrored current.  Kills a
    branch choice by the wrong threshold in derive (``> 0`` -> ``> 1``: the beam's 5.46 A
    hides it, the ball's 0.86 A does not), which the beam-only tests above let survive."""
    plant = registered_plants()[name]
    d = derive(plant)
    nominal = {f.symbol: f.default for f in plant.params.fields}
    x = [f.default for f in plant.state]
    state = {f.symbol: v for f, v in zip(plant.state, x)}
    F = [float(c.subs(state).subs(nominal)) for c in d.flat_map]
    back = d.flat_inverse(branch).subs(dict(zip(d.FLAT, F))).subs(nominal)
    expect = x[:-1] + [branch * abs(x[-1])]
    assert [float(v) for v in back] == pytest.approx(expect, rel=1e-9, abs=1e-12)
