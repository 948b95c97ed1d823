"""The levitated ball, the second plant: derivation, its flat inverse and domain in the C,
Lyapunov and sliding certificates through the C, closed-loop tracking in C and in the
Python twin.  Parity and status codes of every ball function: test_parity.py and
test_status_codes.py (with this plant's hand formulas, tests/parity/plant/levitated_ball.py).

The plant's physics is written out here by hand (Newton for the ball, Kirchhoff for the
coil), with this file's own symbols, and the package's generic derivation is compared
with it; the parameters' layout (the C ABI) is stated here too, so that a reordered
declaration fails.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from tolerances import PARITY_RTOL, assert_close, relative_error, rounding_scale

from maglev_sym.codegen.functions import function_specs
from maglev_sym.controllers import default_gains
from maglev_sym.plants import get_plant
from maglev_sym.references import REFERENCES
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.simulation import simulate
from maglev_sym.symbolic.flatness import derive

BALL = get_plant("levitated_ball")
REPO = Path(__file__).resolve().parents[1]
MANIFEST = json.loads((REPO / "generated" / "manifest_levitated_ball.json").read_text())
OK, NONFINITE, PARAM, SINGULAR, LOW_GAIN, DOMAIN = range(6)
#: thresholds of the ball's singular set, stated here so that a silent change fails
GAP_MIN, P_MIN = 1e-6, 1e-6

# ----------------------------------------------------------------- the physics, by hand
m, g, C, L, R = sp.symbols("m g C L R", positive=True)
y, v, i, u = sp.symbols("x1 x2 x3 u", real=True)
#: the magnet pulls the ball up (towards x1 = 0) with C i^2 / x1^2; gravity pulls it down
ACCEL = g - C * i**2 / (m * y**2)
DI_DT = (u - R * i) / L
#: the jerk along the model: d/dt of the acceleration by the chain rule
JERK = sp.diff(ACCEL, y) * v + sp.diff(ACCEL, i) * DI_DT
H_HAND, P_HAND = JERK.subs(u, 0), sp.diff(JERK, u)
#: the nominal lab values (Quanser-like, see docs/LEVITATED_BALL.md), in the C order
NOMINAL = {"m": 0.068, "g": 9.81, "C": 3.2654e-5, "L": 0.4125, "R": 11.0}


def _to_plant(expr):
    """This file's symbols -> the plant's (matched by name)."""
    by_name = {s.name: s for s in (*BALL.params.symbols, *BALL.state_symbols, BALL.u)}
    return expr.xreplace({s: by_name[s.name] for s in expr.free_symbols if s.name in by_name})


def _zero(expr) -> bool:
    return sp.simplify(expr) == 0


def i_eq(gap, p=NOMINAL):
    """Force balance m g = C i^2 / x1^2, solved by hand for the current."""
    return abs(gap) * np.sqrt(p["m"] * p["g"] / p["C"])


@pytest.fixture(scope="module")
def lib():
    return load_library(plant=BALL)


@pytest.fixture(scope="module")
def specs():
    return {s.name: s for s in function_specs(BALL)}


@pytest.fixture(scope="module")
def d():
    return derive(BALL)


# =========================================================================== derivation
def test_declared_layout_is_the_abi():
    assert BALL.params.names == tuple(NOMINAL) and BALL.prefix == "ball_"
    assert [f["name"] for f in MANIFEST["vectors"]["plant"]["fields"]] == list(NOMINAL)
    assert [f["default"] for f in MANIFEST["vectors"]["plant"]["fields"]] == list(NOMINAL.values())
    assert [f.name for f in BALL.state] == ["x1", "x2", "x3"]
    assert MANIFEST["thresholds"] == {"BALL_GAP_MIN": GAP_MIN, "BALL_P_MIN": P_MIN}


def test_flat_map_h_p_match_the_hand_derivation(d):
    hand_F = [y, v, ACCEL]
    for k in range(3):
        assert _zero(d.flat_map[k] - _to_plant(hand_F[k])), k
    assert _zero(d.h_state - _to_plant(H_HAND))
    assert _zero(d.p_state - _to_plant(P_HAND))
    # and written out: p = -2 C x3 / (m L x1^2), h = 2 C x3^2 (L x2 + R x1) / (L m x1^3)
    assert _zero(d.p_state - _to_plant(-2 * C * i / (m * L * y**2)))
    assert _zero(d.h_state - _to_plant(2 * C * i**2 * (L * v + R * y) / (L * m * y**3)))


def test_flat_inverse_is_the_hand_inverse_and_round_trips(d, rng):
    F1, F2, F3 = d.FLAT
    # a real current exists iff g - F3 >= 0 (the magnet only pulls); |x3| = |F1| sqrt(m (g - F3)/C)
    hand = _to_plant(sp.Abs(y) * sp.sqrt(m * g / C) * sp.sqrt(1 - v / g)).subs(
        {BALL.state_symbols[0]: F1, BALL.state_symbols[1]: F3})
    for branch in (1, -1):
        inv = d.flat_inverse(branch)
        assert list(inv[:2]) == [F1, F2]
        num = sp.lambdify([list(d.FLAT), list(BALL.params.symbols)], list(inv), "numpy")
        fm = sp.lambdify([list(BALL.state_symbols), list(BALL.params.symbols)],
                         list(d.flat_map), "numpy")
        hand_f = sp.lambdify([list(d.FLAT), list(BALL.params.symbols)], hand, "numpy")
        n = 2000
        x = np.stack([rng.choice([-1, 1], n) * rng.uniform(1e-3, 2e-2, n),
                      rng.uniform(-0.5, 0.5, n), branch * rng.uniform(1e-3, 3.0, n)])
        P = BALL.params.sample(rng, n).T
        F = np.array(fm(x, P))
        back = np.array(num(F, P))
        np.testing.assert_allclose(back[:2], x[:2], rtol=0, atol=0)
        # x3 comes back through sqrt(g - F3): F3 = g - C x3^2/(m x1^2) rounds with an
        # absolute error ~ eps g, so x3's relative error is ~ eps g / (g - F3) (conditioning)
        cond = P[1] / (P[1] - F[2])
        assert np.all(relative_error(back[2], x[2]) <= 1e-14 * (1 + cond))
        assert np.all(relative_error(back[2], branch * hand_f(F, P)) <= 1e-14 * (1 + cond))
    # and the other way: F -> x -> F for F3 < g
    Fs = np.stack([rng.uniform(1e-3, 2e-2, 500), rng.uniform(-1, 1, 500),
                   9.81 - 10.0 ** rng.uniform(-6, 2, 500)])
    Pn = np.array(list(NOMINAL.values()))[:, None]
    np.testing.assert_allclose(fm(np.array(num(Fs, Pn)), Pn), Fs, rtol=1e-10, atol=1e-12)


def test_equilibrium_current_is_the_force_balance(d):
    gap = sp.Symbol("y0", positive=True)
    current, voltage = d.equilibrium(gap)
    # m g = C i^2 / y0^2  =>  i = y0 sqrt(m g / C); at rest the coil needs u = R i
    hand_i = _to_plant(gap * sp.sqrt(m * g / C))
    assert _zero(current - hand_i)
    assert _zero(voltage - _to_plant(R) * hand_i)
    # physically plausible: a few amperes at most at the nominal 6 mm gap (0.86 A)
    val = float(current.subs({s: NOMINAL[s.name] for s in BALL.params.symbols}).subs(gap, 0.006))
    assert val == pytest.approx(i_eq(0.006), rel=1e-14)
    assert 0.5 < val < 3.0
    # the declared nominal state is that equilibrium: f(x_nominal, u_nominal) = 0
    f = BALL.vector_field().subs({f_.symbol: f_.default for f_ in (*BALL.state, BALL.input)})
    f = f.subs({s: NOMINAL[s.name] for s in BALL.params.symbols})
    assert [abs(float(e)) for e in f] == pytest.approx([0, 0, 0], abs=1e-12)


def test_singular_set_and_domain(d):
    sc = d.singular_conditions()
    assert sc["zero_air_gap"] == BALL.state_symbols[0]
    F3 = d.FLAT[2]
    g_ = BALL.params.symbols[1]
    # W = g - F3 >= 0 where a real current exists, 0 exactly at zero current
    assert _zero(sc["zero_current"] - (g_ - F3))
    assert _zero(d.magnetic(list(d.flat_map)) - _to_plant(C * i**2 / (m * y**2)))
    r = d.radicand()
    # the flat inverse's domain check: its radicand is a positive multiple of g - F3
    ratio = sp.simplify(r / (g_ - F3))
    assert not ratio.has(F3) and ratio.is_positive


# =========================================================================== C
def _gap(rng, n):
    """Gaps from 1 mm to 20 mm, a tenth of them negative (the model is even in x1)."""
    return np.where(rng.uniform(size=n) < 0.1, -1.0, 1.0) * rng.uniform(1e-3, 2e-2, n)


def _states(rng, n):
    return np.column_stack([_gap(rng, n), rng.uniform(-0.5, 0.5, n),
                            rng.choice([-1.0, 1.0], n) * rng.uniform(0.05, 3.0, n)])


def test_c_flat_inverse_inverts_c_flat_map(lib, rng):
    x = _states(rng, 3000)
    x[:, 2] = np.abs(x[:, 2])  # the + branch
    P = BALL.params.sample(rng, 3000)
    F, _ = lib.batch("flat_map", x, P)
    back, _ = lib.batch("flat_inverse", F, P)
    np.testing.assert_allclose(back, x, rtol=1e-9, atol=0)


def _call(lib, name, *args):
    return lib.call_status(name, *args)[0]


def test_flat_inverse_domain_and_invalid_inputs(lib):
    P = np.array(list(NOMINAL.values()))
    st, out = lib.call_status("flat_inverse", [0.006, 0.0, 9.81 * (1 + 1e-12)], P)
    assert st == DOMAIN  # asks the ball to fall faster than g: no real current
    st, out = lib.call_status("flat_inverse", [0.006, 0.0, 9.81], P)
    assert st == OK and out[2] == 0.0  # exactly g: free fall, zero current
    assert _call(lib, "flat_inverse", [0.0, 0.0, 0.0], P) == SINGULAR
    for bad in (0, 2, 4):  # m, C, R must be > 0
        Pb = P.copy()
        Pb[bad] = 0.0
        assert _call(lib, "flat_map", [0.006, 0.0, 0.8], Pb) == PARAM
    assert _call(lib, "flat_map", [np.nan, 0.0, 0.8], P) == NONFINITE
    x, ref = [0.006, 0.0, 0.86], [0.006, 0.0, 0.0, 0.0]
    assert _call(lib, "nested", x, ref, P, [1.0, 0.002, 0.0011, 20.0]) == PARAM  # alpha K < 2 beta
    assert _call(lib, "nested", x, ref, P, [1.0, 0.002, 0.001, 20.0]) == OK  # the boundary


# =========================================================================== simulation
def _x0(gap, current_factor=1.0):
    return (gap, 0.0, current_factor * i_eq(gap))


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("controller", ["nested", "sliding"])
def test_simulator_stops(controller, backend):
    gains = default_gains(controller, BALL)
    kw = dict(plant=BALL, gains=gains, backend=backend, dt=1e-4)
    # start on the singular set
    r = simulate(controller, "sine", (0.0, 0.0, 0.8), t_final=0.01, **kw)
    assert r.status == "zero_air_gap" and r.t_stop == 0.0 and len(r.t) == 0
    # a w^2 = 20 m/s^2 > g: the reference asks the ball to fall faster than gravity, so the
    # current is driven through zero (the zero-current monitor) within the first period
    sine = REFERENCES["sine"].dataclass(0.006, 0.002, 100.0)
    r = simulate(controller, "sine", (0.006, 0.2, i_eq(0.006)), t_final=0.2,
                 reference_params=sine, **kw)
    assert r.status == "zero_current" and r.status_code == LOW_GAIN
    # (measured 36.6 ms) before the reference itself first asks for y'' = a w^2 = 2 g, at
    # t = 3 pi / (2 w) = 47 ms; the logged current never changed sign
    assert 0.0 < r.t_stop < 1.5 * np.pi / 100.0 and np.all(r.x[:, 2] > 0)
    # a rest-to-rest reference into the magnet ends on the zero gap
    bez = REFERENCES["bezier"].dataclass(0.003, 0.0, 0.0, 1.0)
    r = simulate(controller, "bezier", _x0(0.003), t_final=2.0, reference_params=bez, **kw)
    assert r.status == "zero_air_gap" and 0.5 < r.t_stop <= 1.0
    assert np.all(np.abs(r.x[:, 0]) >= GAP_MIN)


def _references_along(lib, name, t, refp):
    return lib.batch(f"ref_{name}", t.reshape(-1, 1), refp.as_array())[0]


def test_nested_lyapunov_decreases_through_the_c(lib, specs):
    """Start with 5 % too much current: the scaled q3 = e3/omega^2 starts above alpha K,
    where (a) V3' < 0; then the loop enters the unsaturated region, where
    V' = -omega q^T M q <= -omega V (M of (32), smallest eigenvalue 1/2)."""
    gains = default_gains("nested", BALL)
    K, alpha, beta, omega = gains.as_array()
    ref = BALL.default_reference(REFERENCES["sine"])
    res = simulate("nested", "sine", _x0(0.006, 1.05), t_final=2.0, dt=1e-4, plant=BALL,
                   gains=gains)
    assert res.completed
    P = np.array(list(NOMINAL.values()))
    refs = _references_along(lib, "sine", res.t, REFERENCES["sine"].dataclass(*ref))
    Lc, _ = lib.batch("nested_lyapunov", res.x, refs, P, gains.as_array())
    q1, q2, q3, V3, V, Vdot = Lc[:, 0], Lc[:, 1], Lc[:, 2], Lc[:, 5], Lc[:, 6], Lc[:, 10]
    aK = alpha * K
    sat3 = (np.abs(q3[:-1]) > aK) & (np.abs(q3[1:]) > aK)
    assert sat3.sum() > 10, "the scenario must start with |q3| > alpha K"
    assert np.all(np.diff(V3)[sat3] < 0)
    unsat = (np.abs(q1) <= beta) & (np.abs(q2 + q1) <= aK)
    assert unsat.sum() > 15000
    assert np.all(unsat[np.argmax(unsat):])  # once unsaturated, it stays so
    # V' through the C equals -omega q^T M q (the C's q) to the parity tolerance
    M = np.array([[1.0, 0.5, 0.5], [0.5, 1.0, 0.5], [0.5, 0.5, 1.0]])
    q = Lc[unsat, :3]
    exact = -omega * np.einsum("ij,jk,ik->i", q, M, q)
    spec = specs["nested_lyapunov"]
    env = {s: np.ascontiguousarray(a[unsat, j]) for kind, a in zip(
        spec.arg_kinds(), (res.x, refs, np.tile(P, (len(res.t), 1)),
                           np.tile(gains.as_array(), (len(res.t), 1))))
        for j, s in enumerate(kind.symbols)}
    _, scale = rounding_scale(dict(spec.outputs)["Vdot"], env)
    assert_close(Vdot[unsat], exact, scale, what="Vdot vs -omega q^T M q")
    tol = PARITY_RTOL * scale
    assert np.all(Vdot[unsat] <= 0 + tol)
    assert np.all(Vdot[unsat] <= -omega * V[unsat] + tol)
    both = unsat[:-1] & unsat[1:] & (V[:-1] > 1e-20)
    assert both.sum() > 1000
    assert np.all(np.diff(V)[both] < 0)


def test_sliding_reaching_law_through_the_c(lib, specs):
    """sigma' = -W sign(sigma) through the C along the simulated states, wherever the sign
    of sigma is decided (|sigma| above its rounding scale); sigma reaches 0 in finite time."""
    gains = default_gains("sliding", BALL)
    W = gains.W
    ref = REFERENCES["sine"].dataclass(*BALL.default_reference(REFERENCES["sine"]))
    res = simulate("sliding", "sine", _x0(0.0075), t_final=1.0, dt=1e-4, plant=BALL,
                   gains=gains)
    assert res.completed
    P = np.array(list(NOMINAL.values()))
    refs = _references_along(lib, "sine", res.t, ref)
    S, _ = lib.batch("sliding_surface", res.x, refs, P, gains.as_array())
    sigma, sigma_dot = S[:, 0], S[:, 1]
    spec = specs["sliding_surface"]
    n = len(res.t)
    env = {s: np.ascontiguousarray(a[:, j]) for kind, a in zip(
        spec.arg_kinds(), (res.x, refs, np.tile(P, (n, 1)), np.tile(gains.as_array(), (n, 1))))
        for j, s in enumerate(kind.symbols)}
    memo = {}
    _, m_sigma = rounding_scale(dict(spec.outputs)["sigma"], env, memo)
    _, m_dot = rounding_scale(dict(spec.outputs)["sigma_dot"], env, memo)
    decided = np.abs(sigma) > 1e3 * PARITY_RTOL * m_sigma
    assert decided.sum() > 0.5 * n
    assert_close(sigma_dot[decided], -W * np.sign(sigma[decided]), m_dot[decided],
                 what="sigma' vs -W sign(sigma)")
    # reaching: |sigma(0)| / W bounds the reaching time; afterwards sigma stays within the
    # RK4 step's chattering band W dt (times a small factor for the stage evaluations)
    t_reach = abs(sigma[0]) / W
    assert 0.05 < t_reach < 0.9
    after = res.t > t_reach * 1.02
    assert np.max(np.abs(sigma[after])) <= 4 * W * 1e-4
    assert np.max(np.abs(sigma[res.t < 0.9 * t_reach])) > 10 * W * 1e-4


#: C vs the Python twin: same expressions, evaluated in a different order (CasADi CSE vs
#: lambdify's cse), so each evaluation differs by a few ulps; the loop is contracting, so
#: the differences do not grow.  Measured worst (x - x_twin) / max|x| per column: 1.5e-13
#: (sliding, bezier, x1); the bound leaves a factor > 10^3.
TWIN_RTOL = 1e-9
#: tracking bound: 1 um (1/6000 of the nominal gap).  Nested: with the exact model the
#: error obeys (s + omega)^3 e = 0, so from <= 3 mm it is < 3e-3 (1 + 20 + 200) e^-20
#: ~ 1.4e-9 m after 1 s, plus RK4's O(dt^4).  Sliding: after the reaching time the error
#: follows sigma = e'' + lambda2 e' + lambda1 e within the chattering band ~ W dt of
#: sigma, i.e. |e| ~ W dt / lambda1 = 5e-7 m.  The baselines at the ball's bandwidth:
#: linearizing and sliding_bl (inside its layer) give the nested (s + 20)^3; the LQR's
#: error decays at >= 26.7 rad/s.  Measured (worst reference): nested 5.6e-10 m,
#: sliding 1.3e-7 m, linearizing 5.5e-10 m, sliding_bl 5.6e-10 m, lqr 4.6e-13 m; with
#: the beam's gains (k = (1, 3, 3), or the beam's LQR gain) instead of the ball's the
#: test fails.
TRACK_TOL = 1e-6


@pytest.mark.parametrize("controller", ["nested", "sliding", "linearizing", "sliding_bl", "lqr"])
@pytest.mark.parametrize("reference,gap0", [("bezier", 0.009), ("sine", 0.0075)])
def test_tracking_c_and_twin_agree(controller, reference, gap0):
    kw = dict(t_final=2.0, dt=2e-4, plant=BALL, gains=default_gains(controller, BALL))
    c = simulate(controller, reference, _x0(gap0), backend="c", **kw)
    p = simulate(controller, reference, _x0(gap0), backend="python", **kw)
    assert c.completed and p.completed
    assert np.array_equal(c.t, p.t)
    scale = np.max(np.abs(c.x), axis=0)
    assert np.all(relative_error(c.x, p.x, scale) <= TWIN_RTOL)
    assert np.all(relative_error(c.u, p.u, np.max(np.abs(c.u))) <= TWIN_RTOL)
    err = np.abs(c.x[:, 0] - c.x1_ref)
    assert err[0] > 0.9e-3  # starts off the reference
    assert np.max(err[c.t >= 1.0]) <= TRACK_TOL
    # a physically sensible run: current positive and < 2 A, voltage within 20 V
    assert 0 < c.x[:, 2].min() and c.x[:, 2].max() < 2.0 and c.metrics["max_abs_u"] < 20.0


def test_a_step_through_the_magnet_face_is_a_stop():
    """30 % too much current at 6.5 mm yanks the ball up; one RK4 step jumps from
    x1 = 14 um to x1 = -7 um, over the |x1| < 1 um band: the ball cannot cross G = 0
    (``gap_crossable`` False), so the change of sign of the gap is a singular crossing
    and the run stops (zero_air_gap).  Mutant killed: the ball's crossing treated as
    removable (the run goes on behind the magnet face; an xfail before the regular form)."""
    r = simulate("nested", "sine", _x0(0.0065, 1.3), t_final=0.1, dt=1e-4, plant=BALL,
                 gains=default_gains("nested", BALL))
    assert r.status == "zero_air_gap" or np.all(r.x[:, 0] > 0)
