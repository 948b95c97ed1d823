"""The integral-action baselines lqi and linearizing_integral: their symbolic properties,
their generated C and their closed loops (parity and statuses of every function:
test_parity.py and test_status_codes.py, which iterate the registry).

* linearizing_integral: the closed loop of its own law and ``dynamics`` on the flat chain
  has the characteristic polynomial s^4 + k3 s^3 + k2 s^2 + k1 s + kz, (s + omega)^4 for
  the defaults (omega of nested_integral on each plant); the declared Routh condition is
  exactly Hurwitz; the Lyapunov matrix solves its equation and V' = -|xi|^2 through the C.
* lqi: the defaults are scipy's Riccati gains of Bryson's weights on an augmented Jacobian
  written out here by hand (both plants); the C's law is the lqr's minus k_z z; the
  Jacobian of the generated closed loop (finite differences of ``stage_lqi``) has the
  design's poles.
* anti-windup (both, both plants): z' = e1 while |u| <= u_max, z' = 0 while clipped.
* closed loops: the twin follows the C with the limit binding; integral action removes
  the offset the static baselines keep under a model error; the ball completes its sine
  with a +10 % mass error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from parity import sample
from sampling import PAPER_PLANT, alpha1, alpha2, flat_F
from tolerances import assert_close, rounding_scale, sympy_env

import maglev_sym as ms
from maglev_sym.controllers import REF, default_gains, lqi
from maglev_sym.controllers import linearizing_integral as li
from maglev_sym.plants import get_plant
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.parameters import PlantParams, plant_params_class

BEAM, BALL = get_plant("beam_balance"), get_plant("levitated_ball")
PLANTS = ("beam_balance", "levitated_ball")
INTEGRAL = ("lqi", "linearizing_integral")
X0 = (0.4, 0.0, 5.4655)  # the sine's start at the equilibrium current (compare.py)
S, OMEGA = sp.Symbol("s"), sp.Symbol("omega", positive=True)
BALL_NOMINAL = {"m": 0.068, "g": 9.81, "C": 3.2654e-5, "L": 0.4125, "R": 11.0}


# =========================================================================== symbolic
class _FlatStub:
    """A derivation whose flat map is REF + E: a law on it is a function of the errors."""

    def __init__(self, E):
        self.plant = type("P", (), {"n": 3})()
        self.flat_map = REF[:3, 0] + E


def _flat_closed_loop_charpoly(gains_subs):
    """det(s I - J) of (z, e1, e2, e3)' = (z'(dynamics), e2, e3, v) at 0, with h = 0,
    p = 1 (so e3' = u - y*''' = v), the reference at 0 and a limit that does not bind."""
    E = sp.Matrix(sp.symbols("E1 E2 E3", real=True))
    d = _FlatStub(E)
    c = li.CONTROLLER
    law = c.law(d, sp.S.Zero, sp.S.One)
    zdot = c.dynamics(d, law, law.u, sp.Integer(1))[0]
    X = [li.Z, *E]
    rhs = sp.Matrix([zdot, E[1], E[2], law.u - REF[3]])
    at0 = {**dict.fromkeys(X, 0), **dict.fromkeys(REF, 0), **gains_subs}
    J = rhs.jacobian(X).subs(at0).applyfunc(sp.piecewise_fold).applyfunc(sp.simplify)
    return sp.expand((S * sp.eye(4) - J).det())


def test_linearizing_integral_closed_loop_is_s_plus_omega_to_the_fourth():
    """From the module's own law and dynamics: s^4 + k3 s^3 + k2 s^2 + k1 s + kz, and
    (s + omega)^4 for gains_for_bandwidth(omega).  Kills a wrong sign or a swapped gain,
    and an integrator of anything but e1."""
    kz, k1, k2, k3 = li.GAINS.symbols
    assert _flat_closed_loop_charpoly({}) == sp.expand(S**4 + k3 * S**3 + k2 * S**2 + k1 * S + kz)
    at = dict(zip(li.GAINS.symbols, li.gains_for_bandwidth(OMEGA)))
    assert sp.expand(_flat_closed_loop_charpoly(at) - (S + OMEGA) ** 4) == 0


@pytest.mark.parametrize("plant", PLANTS)
def test_linearizing_integral_defaults_are_nested_integrals_bandwidth(plant):
    """The defaults are (s + omega)^4 at nested_integral's omega of the plant (5.5 on the
    beam, 20 on the ball).  Kills stale or beam-valued ball defaults."""
    w = default_gains("nested_integral", plant).omega
    assert w == {"beam_balance": 5.5, "levitated_ball": 20.0}[plant]
    np.testing.assert_allclose(default_gains("linearizing_integral", plant).as_array(),
                               [w**4, 4 * w**3, 6 * w**2, 4 * w], rtol=1e-15)


def test_linearizing_integral_declared_constraint_is_exactly_hurwitz():
    """Over random positive gains, the declared validator accepts exactly the Hurwitz
    quartics (roots by numpy).  Kills a Routh condition with a wrong term or side."""
    rng = np.random.default_rng(5)
    g = 10.0 ** rng.uniform(-2, 3, (4000, 4))
    ok = li.GAINS.admissible(g)
    hurwitz = np.array([np.all(np.roots([1.0, k3, k2, k1, kz]).real < 0) for kz, k1, k2, k3 in g])
    assert 500 < ok.sum() < 3500
    assert np.array_equal(ok, hurwitz)


def test_linearizing_integral_lyapunov_matrix_solves_its_equation():
    """A^T P + P A = -I symbolically, P > 0 at three bandwidths.  Kills a P of another
    companion matrix (a transposed or sign-flipped row) and a dropped solution entry."""
    A, P = li.companion(), li.lyapunov_matrix()
    assert (A.T * P + P * A + sp.eye(4)).applyfunc(sp.simplify) == sp.zeros(4, 4)
    for w in (1.0, 5.5, 20.0):
        Pd = np.array(P.subs(dict(zip(li.GAINS.symbols, li.gains_for_bandwidth(w)))), dtype=float)
        assert np.all(np.linalg.eigvalsh(Pd) > 0)


def test_linearizing_integral_lyapunov_derivative_is_minus_xi_squared_through_c(lib, specs, rng):
    """On the exact model xi' = A(k) xi, so V' = -|xi|^2 (xi = (z, e)): the C's V'
    (plant + controller, unsimplified) equals it on the accepted parity rows.  Kills a
    certificate without z, a V' along the model instead of the true loop, a stale P."""
    name = "linearizing_integral_lyapunov"
    args = sample(BEAM, specs[name], lib, rng)
    _, st = lib.batch(name, *args, check=False)
    assert (st == 0).sum() > 3000
    xa, ref, plant, gains = (a[st == 0] for a in args)
    out, _ = lib.batch(name, xa, ref, plant, gains)
    e = flat_F(xa[:, :3], plant) - ref[:, :3]
    np.testing.assert_array_equal(out[:, :2], np.column_stack([xa[:, 3], e[:, 0]]))
    env = sympy_env(specs[name], [xa, ref, plant, gains])
    _, m = rounding_scale(specs[name].outputs[5][1], env)
    xi2 = xa[:, 3] ** 2 + np.sum(e**2, axis=1)
    assert_close(out[:, 5], -xi2, m, what="V' = -|xi|^2")
    assert np.all(out[xi2 > 0, 4] > 0)  # V > 0 for Hurwitz gains


# =========================================================================== lqi design
def _beam_jacobian(angle=0.4, plant=PAPER_PLANT):
    """A, B of (1) at rest at ``angle``: x2' = a1 x3^2 / sin^2 x1 - a2 cos x1, by hand."""
    a1, a2, L, R = alpha1(plant), alpha2(plant), plant[6], plant[7]
    s, c = math.sin(angle), math.cos(angle)
    i0 = s * math.sqrt(a2 * c / a1)
    A = np.array([[0.0, 1.0, 0.0],
                  [-2 * a1 * i0**2 * c / s**3 + a2 * s, 0.0, 2 * a1 * i0 / s**2],
                  [0.0, 0.0, -R / L]])
    return A, np.array([[0.0], [0.0], [1.0 / L]])


def _ball_jacobian(gap=0.006, p=BALL_NOMINAL):
    """A, B of m x1'' = m g - C x3^2 / x1^2, L x3' = u - R x3 at rest at ``gap``."""
    i0 = gap * math.sqrt(p["m"] * p["g"] / p["C"])
    A = np.array([[0.0, 1.0, 0.0],
                  [2 * p["C"] * i0**2 / (p["m"] * gap**3), 0.0, -2 * p["C"] * i0 / (p["m"] * gap**2)],
                  [0.0, 0.0, -p["R"] / p["L"]]])
    return A, np.array([[0.0], [0.0], [1.0 / p["L"]]])


def _rest(plant):
    """(x at rest at the design point with its current by hand, the plant's C vector)."""
    if plant == "beam_balance":
        a1, a2, y = alpha1(PAPER_PLANT), alpha2(PAPER_PLANT), 0.4
        return np.array([y, 0.0, math.sin(y) * math.sqrt(a2 * math.cos(y) / a1)]), PAPER_PLANT
    p, y = BALL_NOMINAL, 0.006
    return (np.array([y, 0.0, y * math.sqrt(p["m"] * p["g"] / p["C"])]),
            np.array([p[k] for k in ("m", "g", "C", "L", "R")]))


def _hand_lqi(plant):
    """K of the LQR on [[A, 0], [(1, 0, 0), 0]], [B; 0] with Q = diag(1 / max^2),
    R = 1 / u_max^2 (the stated maxima), by scipy; and the augmented (A, B)."""
    A, B = _beam_jacobian() if plant == "beam_balance" else _ball_jacobian()
    M = lqi.BRYSON_BEAM if plant == "beam_balance" else lqi.BRYSON_BALL
    Aa = np.block([[A, np.zeros((3, 1))], [np.array([[1.0, 0, 0, 0]])]])
    Ba = np.vstack([B, [[0.0]]])
    Q = np.diag([1 / M[k] ** 2 for k in ("dx1", "dx2", "dx3", "z")])
    R = np.array([[1 / M["u"] ** 2]])
    P = scipy.linalg.solve_continuous_are(Aa, Ba, Q, R)
    return (Ba.T @ P).ravel() / R[0, 0], Aa, Ba, M


@pytest.mark.parametrize("plant", PLANTS)
def test_lqi_defaults_are_the_riccati_gains_of_brysons_weights(plant):
    """Kills stale defaults, a Jacobian on the wrong plant or point, the integral appended
    on the wrong state, and Bryson's rule with a missing square."""
    K, Aa, Ba, M = _hand_lqi(plant)
    np.testing.assert_allclose(lqi.augmented_jacobian(plant=plant)[0], Aa, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(default_gains("lqi", plant).as_array(), K, rtol=1e-9)
    np.testing.assert_allclose(lqi.lqi_gains(M, plant=plant), K, rtol=1e-9)
    # the (z, z) entry of the Riccati equation (z drives nothing): k_z^2 R = Q_zz
    assert abs(K[3]) == pytest.approx(M["u"] / M["z"], rel=1e-9)
    assert np.all(np.linalg.eigvals(Aa - Ba @ K[None]).real < 0)


@pytest.mark.parametrize("plant", PLANTS)
def test_lqi_is_the_lqr_law_minus_the_integral_gain_through_c(plant):
    """u_lqi(x, z; K, k_z) = u_lqr(x; K) - k_z z on random states: the flat feedforward
    and the state feedback are the lqr's.  Kills a wrong sign of k_z."""
    lib = load_library(plant=plant)
    rng = np.random.default_rng(7)
    x0, prm = _rest(plant)
    y0 = x0[0]
    K = default_gains("lqi", plant).as_array()
    for _ in range(100):
        x = x0 * (1 + rng.uniform(-0.05, 0.05, 3))
        ref = [y0 * (1 + rng.uniform(-0.05, 0.05)), 0.0, 0.0, 0.0]
        z = rng.normal(0, 1e-3 * y0)
        zdot, u = lib.call("lqi", np.append(x, z), ref, prm, K, [math.inf])
        u_lqr = lib.call("lqr", x, ref, prm, K[:3])[0]
        assert u == pytest.approx(u_lqr - K[3] * z, rel=1e-12, abs=1e-12 * abs(u_lqr))
        assert zdot == x[0] - ref[0]


def _closed_loop_jacobian(lib, name, xa0, ref, prm, gains, h):
    """Central differences of (x', z') of ``stage_<name>`` at xa0 (no voltage limit)."""
    J = np.zeros((4, 4))
    for j in range(4):
        d = np.zeros(4)
        d[j] = h[j]
        fp = lib.call(f"stage_{name}", xa0 + d, ref, prm, prm, gains, [math.inf])[:4]
        fm = lib.call(f"stage_{name}", xa0 - d, ref, prm, prm, gains, [math.inf])[:4]
        J[:, j] = (fp - fm) / (2 * h[j])
    return J


@pytest.mark.parametrize("plant", PLANTS)
def test_generated_closed_loops_have_the_designed_poles(plant):
    """The Jacobian of the generated closed loop (plant + law + z' of the C stage) at rest
    at the design point: lqi's eigenvalues are those of A_a - B_a K (by hand), and
    linearizing_integral's characteristic polynomial is (s + omega)^4.  Kills a law whose
    linearisation is not the design (sign, missing term, z' of the wrong error)."""
    lib = load_library(plant=plant)
    x0, prm = _rest(plant)
    xa0, ref = np.append(x0, 0.0), [x0[0], 0.0, 0.0, 0.0]
    h = 1e-6 * np.array([x0[0], x0[0], x0[2], x0[0]])
    K, Aa, Ba, _ = _hand_lqi(plant)
    J = _closed_loop_jacobian(lib, "lqi", xa0, ref, prm, K, h)
    want = np.sort_complex(np.linalg.eigvals(Aa - Ba @ K[None]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(J)), want, rtol=1e-5)
    g = default_gains("linearizing_integral", plant).as_array()
    J = _closed_loop_jacobian(lib, "linearizing_integral", xa0, ref, prm, g, h)
    w = g[3] / 4
    np.testing.assert_allclose(np.poly(J), [1, 4 * w, 6 * w**2, 4 * w**3, w**4], rtol=1e-5)


# =========================================================================== anti-windup
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("name", INTEGRAL)
def test_anti_windup_holds_the_integral_while_the_voltage_is_clipped(plant, name):
    """With the limit at half or twice the law's |u|: clipped, u = +-u_max and z' = 0;
    within, u is the unlimited law's and z' = e1.  Kills no anti-windup, a condition on
    the clipped voltage (never above the limit) and an inverted condition."""
    lib = load_library(plant=plant)
    rng = np.random.default_rng(11)
    x0, prm = _rest(plant)
    g = default_gains(name, plant).as_array()
    n_clipped = n_free = 0
    for _ in range(200):
        x = x0 * (1 + rng.uniform(-0.1, 0.1, 3))
        ref = [x0[0] * (1 + rng.uniform(-0.05, 0.05)), 0.0, 0.0, 0.0]
        xa = np.append(x, rng.normal(0, 1e-3 * x0[0]))
        zdot, u = lib.call(name, xa, ref, prm, g, [math.inf])
        assert zdot == pytest.approx(x[0] - ref[0], rel=1e-12, abs=1e-15)
        umax = abs(u) * rng.choice([0.5, 2.0])
        out = lib.call(name, xa, ref, prm, g, [umax])
        if abs(u) > umax:
            n_clipped += 1
            assert out[1] == math.copysign(umax, u) and out[0] == 0.0
        else:
            n_free += 1
            assert out[1] == u and out[0] == zdot
    assert n_clipped > 50 and n_free > 50


@pytest.mark.parametrize("name", INTEGRAL)
def test_python_twin_follows_the_c_with_the_limit_binding(name):
    """ZOH 5 ms, a model error and u_max = 20 V, which the laws exceed at the start
    (the anti-windup runs in both simulators).  Kills a twin that integrates z while
    clipped, or holds it while not, differently from the generated simulator."""
    kw = dict(x0=X0, t_final=1.0, dt=1e-3, controller_params=PlantParams().perturbed(m=0.05),
              u_max=20.0, sample_period=5e-3)
    c = ms.simulate(name, "sine", backend="c", **kw)
    p = ms.simulate(name, "sine", backend="python", **kw)
    assert c.status == p.status == "completed"
    assert np.max(np.abs(c.u)) == 20.0
    np.testing.assert_allclose(c.x, p.x, rtol=0, atol=1e-11)
    np.testing.assert_allclose(c.u, p.u, rtol=0, atol=1e-9)


# =========================================================================== closed loops
def _tail_rms(res, start):
    tail = res.t >= start - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


@pytest.mark.parametrize("error", [{"m": 0.05}, {"Ce": -0.05}, {"R": 0.05}])
def test_integral_action_removes_the_offset_of_a_model_error(error):
    """Sine from the equilibrium current, ZOH 5 ms, |u| <= 30 V, one parameter of the
    controller's model 5 % off: lqi and linearizing_integral meet 1e-3 rad (lqi 1e-4),
    the static lqr of the registry does not (docs/INTEGRAL_BASELINES.md).  Kills a
    baseline without integral action or with the integral's sign reversed."""
    kw = dict(x0=X0, t_final=16.0, dt=1e-3, u_max=30.0, sample_period=5e-3,
              controller_params=PlantParams().perturbed(**error))
    runs = {n: ms.simulate(n, "sine", **kw) for n in ("lqi", "linearizing_integral", "lqr")}
    assert all(r.completed for r in runs.values())
    tails = {n: _tail_rms(r, 8.0) for n, r in runs.items()}
    assert tails["lqi"] < 1e-4 and tails["linearizing_integral"] < 1e-3 < tails["lqr"]
    assert np.max(np.abs(runs["lqi"].u)) == 30.0  # its start transient hits the limit


@pytest.mark.parametrize("name", INTEGRAL)
def test_ball_tracks_its_sine_with_a_ten_percent_mass_error(name):
    """The ball's defaults: its sine (6 mm +- 1 mm, 0.5 Hz) from the equilibrium current,
    the controller's mass 10 % high, ZOH 1 ms, |u| <= 30 V: completes, tail RMS < 50 um
    (the worst of docs/INTEGRAL_BASELINES.md's 9 ball cases at 1 ms: 7.5 and 9.1 um).
    Kills beam-valued ball defaults and an integrator that cannot hold the mass error."""
    ball = plant_params_class(BALL)
    x0 = tuple(f.default for f in BALL.state)
    res = ms.simulate(name, "sine", x0, t_final=4.0, dt=1e-4, plant=BALL,
                      gains=default_gains(name, BALL), controller_params=ball().perturbed(m=0.1),
                      sample_period=1e-3, u_max=30.0)
    assert res.completed, res.status
    assert _tail_rms(res, 2.0) < 5e-5


def test_bryson_weights_refuse_a_bad_maximum():
    """ValueError names the maximum; the weights are 1 / max^2.  Kills a missing square
    and a zero maximum turned into an infinite weight."""
    with pytest.raises(ValueError, match="'z' must be a finite number > 0"):
        lqi.bryson_weights(dict(lqi.BRYSON_BEAM, z=0.0))
    with pytest.raises(ValueError, match="'u'"):
        lqi.bryson_weights({k: v for k, v in lqi.BRYSON_BEAM.items() if k != "u"})
    Q, R = lqi.bryson_weights(lqi.BRYSON_BEAM)
    np.testing.assert_allclose(np.diag(Q), [1e4, 1e2, 1.0, 1e6])
    assert R[0, 0] == pytest.approx(1 / 900)
