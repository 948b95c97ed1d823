"""The baseline controllers (linearizing, lqr, sliding_bl): generated C, certificates,
tracking, and the matched-bandwidth rule (parity and statuses: test_parity.py and
test_status_codes.py).

* Identities through the C on the parity samples (tests/parity/), from formulas written out
  here (``sampling.py``): V' = -|e|^2 for the linearizing controller on the exact model,
  sigma' = -W sat(sigma/phi) for the boundary layer, the LQR input u*(t) - K dx from the
  flat parametrisation u* = L x3*' + R x3*.
* Certificates along a simulated closed loop (C simulator, paper's sine from the
  equilibrium current): V decreases (linearizing, LQR cost-to-go), |sigma| decreases.
* Tracking of the sine reference in the C simulator, and the Python twin agrees.
* Matched bandwidth: the characteristic polynomials of the linearised closed loops.
* Second plant: the levitated ball's declared baseline gains follow the same rules at
  its bandwidth (LQR from a hand-written Jacobian), and no LQR there is as slow as the
  matched rate (the design function refuses); its tracking: test_levitated_ball.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from parity import sample
from sampling import PAPER_PLANT, alpha1, alpha2, flat_F
from tolerances import assert_close, rounding_scale, sympy_env

from maglev_sym.controllers import default_gains
from maglev_sym.plants import get_plant

X0_EQ = (0.4, 0.0, 5.4655)  # the paper's sine start at the equilibrium current
SINE = np.array([0.4, 0.1, math.pi / 4])


def _accepted(lib, specs, name, rng):
    """The accepted rows of ``name``'s parity sample (tests/parity/: from the declarations,
    with the boundary layer's edges for sliding_bl)."""
    args = sample(get_plant(), specs[name], lib, rng)
    _, st = lib.batch(name, *args, check=False)
    assert (st == 0).sum() > 5000
    return [a[st == 0] for a in args]


# =========================================================================== identities
def test_linearizing_lyapunov_derivative_is_minus_e_squared_through_c(lib, specs, rng):
    """On the exact model the error chain is e' = A(k) e, and A^T P + P A = -I gives
    V' = -|e|^2: the C's V' (plant + controller, unsimplified) equals it."""
    x, ref, plant, gains = _accepted(lib, specs, "linearizing_lyapunov", rng)
    out, _ = lib.batch("linearizing_lyapunov", x, ref, plant, gains)
    e = flat_F(x, plant) - ref[:, :3]
    spec = specs["linearizing_lyapunov"]
    env = sympy_env(spec, [x, ref, plant, gains])
    _, m_e = rounding_scale(spec.outputs[2][1], env)  # e3 is a difference: its own scale
    assert_close(out[:, 2], e[:, 2], m_e, rtol=1e-11, what="e3 vs flat_F")
    np.testing.assert_allclose(out[:, :2], e[:, :2], rtol=0, atol=0)
    _, m = rounding_scale(spec.outputs[4][1], env)
    assert_close(out[:, 4], -np.sum(e**2, axis=1), m, what="V' = -|e|^2")
    assert np.all(out[:, 3] > 0)  # V > 0 for Hurwitz gains, e != 0


def test_sliding_bl_reaching_law_through_c(lib, specs, rng):
    """sigma' = -W sign(sigma) outside the layer and -W sigma / phi inside it."""
    x, ref, plant, g = _accepted(lib, specs, "sliding_bl_surface", rng)
    out, _ = lib.batch("sliding_bl_surface", x, ref, plant, g)
    W, phi, lam1, lam2 = g.T
    e = flat_F(x, plant) - ref[:, :3]
    sigma_hand = e[:, 2] + lam2 * e[:, 1] + lam1 * e[:, 0]
    spec = specs["sliding_bl_surface"]
    env = sympy_env(spec, [x, ref, plant, g])
    _, m = rounding_scale(spec.outputs[0][1], env)
    assert_close(out[:, 0], sigma_hand, m, rtol=1e-11, what="sigma")
    outside = np.abs(out[:, 0]) > phi
    expected = np.where(outside, -W * np.sign(out[:, 0]), -W * out[:, 0] / phi)
    _, m = rounding_scale(spec.outputs[1][1], env)
    assert outside.sum() > 1000 and (~outside).sum() > 1000
    assert_close(out[:, 1], expected, m, what="sigma' = -W sat(sigma/phi)")


def test_lqr_input_is_the_flat_feedforward_minus_state_feedback(lib, specs, rng):
    """u = u* - K (x - x*), with x* = (r0, r1, x3*) and u* = L x3*' + R x3* written out
    from (1): x3* = l |sin r0| sqrt(J W / Ce), W = r2 + alpha2 cos r0; on the rows where
    W >= alpha2 / 100 (a smaller W is the difference of two rounded values of size alpha2:
    its conditioning, not the formula, would set the error)."""
    x, ref, plant, K = _accepted(lib, specs, "lqr", rng)
    well = ref[:, 2] + alpha2(plant) * np.cos(ref[:, 0]) >= alpha2(plant) / 100
    assert well.sum() > 3000
    x, ref, plant, K = x[well], ref[well], plant[well], K[well]
    u, _ = lib.batch("lqr", x, ref, plant, K)
    dev, _ = lib.batch("lqr_deviation", x, ref, plant, K)
    Ce, J, l, L, R = plant[:, 0], plant[:, 1], plant[:, 2], plant[:, 6], plant[:, 7]
    r0, r1, r2, r3 = ref.T
    a2 = alpha2(plant)
    W = r2 + a2 * np.cos(r0)
    Wdot = r3 - a2 * np.sin(r0) * r1
    c = l * np.sqrt(J / Ce)
    x3s = c * np.abs(np.sin(r0)) * np.sqrt(W)
    x3s_dot = c * (np.sign(np.sin(r0)) * np.cos(r0) * r1 * np.sqrt(W)
                   + np.abs(np.sin(r0)) * Wdot / (2 * np.sqrt(W)))
    u_ref = L * x3s_dot + R * x3s
    dx = x - np.column_stack([r0, r1, x3s])
    scale = np.abs(L * x3s_dot) + np.abs(R * x3s) + np.sum(np.abs(K * dx), axis=1) + np.abs(
        K[:, 2] * x3s)
    assert_close(dev[:, :3], dx, np.abs(x) + np.abs(np.column_stack([r0, r1, x3s])),
                 rtol=1e-11, what="dx")
    assert_close(u[:, 0], u_ref - np.sum(K * dx, axis=1), scale, rtol=1e-11, what="u")
    # dx' = f(x, u) - x*': the first row is x2 - r1 exactly
    np.testing.assert_allclose(dev[:, 3], x[:, 1] - r1, rtol=1e-14, atol=1e-14)


# =========================================================================== closed loops
def _run(controller, **kw):
    import maglev_sym as ms

    kw = dict(dict(x0=X0_EQ, t_final=16.0, dt=1e-3), **kw)
    return ms.simulate(controller, "sine", **kw)


def _refs_at(lib, t):
    out, _ = lib.batch("ref_sine", np.asarray(t).reshape(-1, 1), SINE)
    return out


def _tail_rms(res, start=8.0):
    tail = res.t >= start - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


@pytest.mark.parametrize("controller", ["linearizing", "lqr", "sliding_bl"])
def test_tracks_the_sine_from_the_equilibrium_current(controller):
    res = _run(controller)
    assert res.completed, res.status
    # exact model, continuous time: the error decays (tail of the second period)
    assert _tail_rms(res) < 1e-3
    assert res.metrics["final_error"] < 1e-4


@pytest.mark.parametrize("controller", ["linearizing", "lqr", "sliding_bl"])
def test_python_twin_agrees_with_the_c_simulator(controller):
    kw = dict(t_final=1.0, sample_period=None)
    c = _run(controller, **kw)
    p = _run(controller, backend="python", **kw)
    assert c.status == p.status == "completed"
    np.testing.assert_allclose(c.t, p.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.x, p.x, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(c.u, p.u, rtol=1e-9, atol=1e-9)
    # and under a zero-order hold with a voltage limit
    kw = dict(t_final=0.5, sample_period=5e-3, u_max=24.7)
    c, p = _run(controller, **kw), _run(controller, backend="python", **kw)
    assert c.status == p.status == "completed"
    np.testing.assert_allclose(c.x, p.x, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(c.u, p.u, rtol=1e-9, atol=1e-9)


def test_linearizing_lyapunov_decreases_along_the_closed_loop(lib):
    res = _run("linearizing")
    g = np.array([1.0, 3.0, 3.0])
    out, _ = lib.batch("linearizing_lyapunov", res.x, _refs_at(lib, res.t), PAPER_PLANT, g)
    V, Vdot = out[:, 3], out[:, 4]
    live = V > 1e-20
    assert live.sum() > 1000
    assert np.all(Vdot[live] < 0)
    assert np.all(np.diff(V) <= 1e-15 * V[:-1])
    assert V[-1] < 1e-6 * V[0]


def _lqr_cost(lib, res, refp):
    from maglev_sym.controllers import lqr

    _, P = lqr.lqr_solution(lqr.Q1_MATCHED, lqr.R_MATCHED)
    ref, _ = lib.batch("ref_sine", res.t.reshape(-1, 1), refp)
    out, _ = lib.batch("lqr_deviation", res.x, ref, PAPER_PLANT, np.array(lqr.GAINS.defaults))
    dx, dxdot = out[:, :3], out[:, 3:]
    V = np.einsum("ni,ij,nj->n", dx, P, dx)
    return V, 2 * np.einsum("ni,ij,nj->n", dx, P, dxdot), dx, dxdot


@pytest.mark.parametrize("x0", [(0.45, 0.0, 5.4655), (0.3, 0.2, 5.0)])
def test_lqr_cost_to_go_decreases_in_regulation_at_the_design_point(lib, x0):
    """Regulation at 0.4 rad (the Jacobian's point): V = dx^T P dx, with P the Riccati
    solution of the default weights and dx, dx' from the C, decreases strictly."""
    from maglev_sym.runtime.parameters import SineReference

    refp = np.array([0.4, 0.0, math.pi / 4])
    res = _run("lqr", x0=x0, reference_params=SineReference(*refp))
    assert res.completed
    V, Vdot, dx, dxdot = _lqr_cost(lib, res, refp)
    live = V > 1e-20
    assert live.sum() > 1000
    assert np.all(Vdot[live] < 0)
    assert np.all(np.diff(V) < 0)
    assert V[-1] < 1e-12 * V[0]
    # dx' from the C is the derivative of the logged dx (central differences: error
    # dt^2 |dx'''| / 6, up to 1e-4 of |dx'| in the fast current transient)
    fd = (dx[2:] - dx[:-2]) / (res.t[2:] - res.t[:-2])[:, None]
    np.testing.assert_allclose(fd, dxdot[1:-1], rtol=0, atol=2e-4 * np.abs(dxdot).max())


def test_lqr_cost_to_go_envelope_decays_while_tracking_the_sine(lib):
    """Tracking the sine (reference in [0.3, 0.5] rad, Jacobian frozen at 0.4 rad) the
    frozen-point V is not monotone (V' > 0 on a few per cent of the steps: it is not a
    Lyapunov function of the time-varying linearisation), but its envelope -- the
    maximum over each second -- decays at least at the rate 2 omega = 2 of V for a
    decay rate 1 of dx, within a margin: by a factor e^-1.5 per second."""
    res = _run("lqr")
    V, Vdot, _, _ = _lqr_cost(lib, res, SINE)
    env = V[:16000].reshape(16, 1000).max(axis=1)
    assert np.all(np.log(env[1:] / env[:-1]) < -1.5)
    assert 0 < np.mean(Vdot > 0) < 0.1


def test_sliding_bl_surface_reaches_the_layer_and_decays(lib):
    """From a state outside the layer (|sigma| > phi): |sigma| decreases at the rate W
    until the layer, then exponentially with rate W / phi."""
    W, phi = 1.5, 1.5
    res = _run("sliding_bl", x0=(0.5, 0.0, 5.0))
    assert res.completed
    out, _ = lib.batch("sliding_bl_surface", res.x, _refs_at(lib, res.t), PAPER_PLANT,
                       [W, phi, 1.0, 2.0])
    sigma, sdot = out[:, 0], out[:, 1]
    assert abs(sigma[0]) > 1.2 * phi
    outside = np.abs(sigma) > phi
    np.testing.assert_allclose(sdot[outside], -W * np.sign(sigma[outside]), rtol=1e-9)
    np.testing.assert_allclose(sdot[~outside], -W * sigma[~outside] / phi, rtol=1e-9,
                               atol=1e-12)
    t_reach = (abs(sigma[0]) - phi) / W  # constant reaching rate
    assert abs(res.t[np.argmax(~outside)] - t_reach) < 2e-3
    assert np.all(np.diff(np.abs(sigma)) <= 1e-12)


# =========================================================================== bandwidth
S = sp.Symbol("s")
OMEGA = sp.Symbol("omega", positive=True)


class _FlatStub:
    """A derivation whose flat map is REF + E: a law on it is a function of the errors."""

    def __init__(self, E):
        from maglev_sym.controllers import REF

        self.plant = type("P", (), {"n": 3})()
        self.flat_map = REF[:3, 0] + E


def _char_poly_of_law(law, subs):
    """s^3 + c3 s^2 + c2 s + c1 of e''' = v(e) linearised at e = 0 (h = 0, p = 1)."""
    from maglev_sym.controllers import REF

    E = sp.Matrix(sp.symbols("E1 E2 E3", real=True))
    v = law(_FlatStub(E), sp.S.Zero, sp.S.One).u - REF[3]
    grad = [sp.simplify(sp.diff(v, Ei).subs({**dict.fromkeys(E, 0), **subs})) for Ei in E]
    return sp.expand(S**3 - grad[2] * S**2 - grad[1] * S - grad[0])


def test_nested_linearisation_is_a_triple_pole_at_minus_omega():
    from maglev_sym.controllers import nested

    poly = _char_poly_of_law(nested.law, {nested.omega: OMEGA})
    assert sp.expand(poly - (S + OMEGA) ** 3) == 0


def test_linearizing_defaults_match_the_nested_closed_loop():
    from maglev_sym.controllers import linearizing as lin

    poly = _char_poly_of_law(lin.law, dict(zip(lin.GAINS.symbols,
                                               lin.gains_for_bandwidth(OMEGA))))
    assert sp.expand(poly - (S + OMEGA) ** 3) == 0
    assert tuple(lin.GAINS.defaults) == (1.0, 3.0, 3.0)  # omega = 1, the paper's nested
    # the Lyapunov matrix solves A^T P + P A = -I symbolically, and is positive definite
    A = lin.companion()
    P = lin.lyapunov_matrix()
    assert (A.T * P + P * A + sp.eye(3)).applyfunc(sp.simplify) == sp.zeros(3, 3)
    Pd = np.array(P.subs(dict(zip(lin.GAINS.symbols, (1, 3, 3)))), dtype=float)
    assert np.all(np.linalg.eigvalsh(Pd) > 0)


def test_sliding_bl_defaults_match_the_nested_closed_loop():
    from maglev_sym.controllers import sliding_bl as sbl

    W, phi, lam1, lam2 = sbl.GAINS.symbols
    poly = _char_poly_of_law(sbl.law, {})  # inside the layer
    assert sp.expand(poly - (S + W / phi) * (S**2 + lam2 * S + lam1)) == 0
    at = dict(zip(sbl.GAINS.symbols, sbl.gains_for_bandwidth(OMEGA)))
    assert sp.expand(poly.subs(at) - (S + OMEGA) ** 3) == 0
    assert tuple(sbl.GAINS.defaults) == (1.5, 1.5, 1.0, 2.0)


def _jacobian_by_hand(angle=0.4, plant=PAPER_PLANT):
    """A, B of (1) at rest at ``angle`` with the equilibrium current, written out."""
    a1, a2 = alpha1(plant), alpha2(plant)
    L, R = plant[6], plant[7]
    s, c = math.sin(angle), math.cos(angle)
    i_eq = s * math.sqrt(a2 * c / a1)  # a1 i^2 / sin^2 = a2 cos
    A = np.array([[0.0, 1.0, 0.0],
                  [-2 * a1 * i_eq**2 * c / s**3 + a2 * s, 0.0, 2 * a1 * i_eq / s**2],
                  [0.0, 0.0, -R / L]])
    return A, np.array([[0.0], [0.0], [1.0 / L]])


def test_lqr_defaults_are_the_riccati_gains_of_the_matched_weights():
    import scipy.linalg

    from maglev_sym.controllers import lqr

    A, B = _jacobian_by_hand()
    np.testing.assert_allclose(lqr.jacobian(0.4)[0], A, rtol=1e-12, atol=1e-12)
    P = scipy.linalg.solve_continuous_are(A, B, np.diag([lqr.Q1_MATCHED, 0, 0]), np.eye(1))
    K = (B.T @ P).ravel()
    np.testing.assert_allclose(lqr.GAINS.defaults, K, rtol=1e-9)
    np.testing.assert_allclose(lqr.lqr_gains(lqr.Q1_MATCHED, 1.0, 0.4), K, rtol=1e-9)
    # the characteristic polynomial of A - B K: its slowest root decays at omega = 1
    poles = np.roots(np.poly(A - B @ K[None]))
    assert abs(np.min(-poles.real) - 1.0) < 1e-8
    np.testing.assert_allclose(lqr.matched_weight(1.0), lqr.Q1_MATCHED, rtol=1e-8)


def test_lqr_cannot_match_the_pole_magnitude():
    """Why the LQR is matched on the decay rate: over weights from 1e-6 to 1e8 every LQR
    pole has magnitude > 4.5 rad/s (the open-loop +-4.585j), never the nested 1 rad/s."""
    import scipy.linalg

    A, B = _jacobian_by_hand()
    assert np.allclose(np.sort(np.abs(np.linalg.eigvals(A)))[:2], 4.5845, atol=1e-4)
    for q in 10.0 ** np.arange(-6, 9):
        for Q in (np.diag([q, 0, 0]), q * np.eye(3)):
            P = scipy.linalg.solve_continuous_are(A, B, Q, np.eye(1))
            poles = np.linalg.eigvals(A - B @ (B.T @ P))
            assert np.min(np.abs(poles)) > 4.5


# =========================================================================== second plant
BALL_NOMINAL = {"m": 0.068, "g": 9.81, "C": 3.2654e-5, "L": 0.4125, "R": 11.0}


def _ball_jacobian_by_hand(gap=0.006, p=BALL_NOMINAL):
    """A, B of m x1'' = m g - C x3^2 / x1^2, L x3' = u - R x3 at rest at ``gap``, by hand."""
    i0 = gap * math.sqrt(p["m"] * p["g"] / p["C"])  # force balance
    A = np.array([[0.0, 1.0, 0.0],
                  [2 * p["C"] * i0**2 / (p["m"] * gap**3), 0.0, -2 * p["C"] * i0 / (p["m"] * gap**2)],
                  [0.0, 0.0, -p["R"] / p["L"]]])
    return A, np.array([[0.0], [0.0], [1.0 / p["L"]]])


def test_ball_defaults_are_the_matched_designs():
    """The ball's declared baseline gains follow the rules at its bandwidth omega = 20 (the
    nested controller's there, beta = 1 mm): k = (w^3, 3 w^2, 3 w); (W, phi, lambda) =
    (beta w^3, beta w^2, w^2, 2 w); the LQR gain is the Riccati gain of a hand-written
    Jacobian at 6 mm with Q = diag(1, 0, 0), R = 1.  Kills stale or beam-valued ball
    defaults and a Jacobian taken on the wrong plant or point."""
    import scipy.linalg

    from maglev_sym.controllers import lqr
    from maglev_sym.plants import get_plant

    ball = get_plant("levitated_ball")
    w, beta = 20.0, 1e-3
    assert default_gains("nested", ball).omega == w and default_gains("nested", ball).beta == beta
    np.testing.assert_allclose(default_gains("linearizing", ball).as_array(),
                               [w**3, 3 * w**2, 3 * w], rtol=1e-15)
    np.testing.assert_allclose(default_gains("sliding_bl", ball).as_array(),
                               [beta * w**3, beta * w**2, w**2, 2 * w], rtol=1e-15)
    A, B = _ball_jacobian_by_hand()
    np.testing.assert_allclose(lqr.jacobian(plant=ball)[0], A, rtol=1e-12)
    P = scipy.linalg.solve_continuous_are(A, B, np.diag([lqr.Q1_BALL, 0, 0]), np.eye(1))
    K = (B.T @ P).ravel()
    np.testing.assert_allclose(default_gains("lqr", ball).as_array(), K, rtol=1e-9)
    poles = np.sort(np.linalg.eigvals(A - B @ K[None]).real)
    np.testing.assert_allclose(poles, [-57.19, -57.17, -26.67], atol=0.01)


def test_no_lqr_on_the_ball_is_as_slow_as_the_matched_rate():
    """By hand the ball's open-loop poles are +-sqrt(2 g / x0) = +-57.18 and -R/L = -26.67;
    over q1 = 1e-6 .. 1e12 no LQR decays slower than R/L, so matched_weight(20) must
    refuse (ValueError) instead of returning a weight.  Kills a silent wrong match."""
    import scipy.linalg

    from maglev_sym.controllers import lqr

    A, B = _ball_jacobian_by_hand()
    assert np.allclose(np.sort(np.linalg.eigvals(A).real),
                       [-math.sqrt(2 * 9.81 / 0.006), -11.0 / 0.4125, math.sqrt(2 * 9.81 / 0.006)])
    for q in 10.0 ** np.arange(-6, 13):
        P = scipy.linalg.solve_continuous_are(A, B, np.diag([q, 0, 0]), np.eye(1))
        poles = np.linalg.eigvals(A - B @ (B.T @ P))
        assert np.min(-poles.real) >= 11.0 / 0.4125 * (1 - 1e-9)
    with pytest.raises(ValueError, match="decays as slowly"):
        lqr.matched_weight(plant="levitated_ball")
    assert lqr.matched_weight() == pytest.approx(lqr.Q1_MATCHED, rel=1e-8)  # the beam: 1


def test_lqr_reference_without_a_real_current_is_an_overflow(lib):
    """A reference with y*'' + alpha2 cos y* < 0 has no reference state (x3*^2 < 0): the
    LQR returns the overflow status (no domain check: tests/contract.py) and writes
    nothing; the linearizing law is defined there."""
    x, plant = [0.4, 0.05, 5.4], PAPER_PLANT
    ref = [0.4, 0.0, -2.0 * alpha2(plant), 0.0]
    st, out = lib.call_status("lqr", x, ref, plant, [-0.9, 5.4, 0.5], fill=-1.0)
    assert st == 6 and out[0] == -1.0
    assert lib.call_status("linearizing", x, ref, plant, [1.0, 3.0, 3.0])[0] == 0
