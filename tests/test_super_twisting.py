"""super_twisting: the super-twisting sliding mode with its integral as a controller state.

* the checked C API ``maglev_super_twisting(xa, ref, plant, gains, umax, out)`` against the
  law written again here in numpy (the surface, |sigma|^(1/2) sign(sigma), h, p from
  ``maglev_h_p``), and the anti-windup (z' = 0 while the voltage is clipped);
* status codes on the singular set (sin x1 = 0: SINGULAR; x3 = 0, p = 0: LOW_GAIN);
* the generated simulator against the Python twin with model errors, continuous time and
  a zero-order hold;
* second-order sliding: sigma reaches a neighbourhood of 0 and stays there, with a
  continuous input (total variation of u per second and the largest step-to-step jump,
  against the paper's discontinuous sliding mode);
* model errors of +-5 %: the integral rejects what enters the jerk channel (L), the F3
  bias of Ce / m leaves the rest error -+eps alpha2 cos x1 / lambda1 (docs/SUPER_TWISTING.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sampling import PAPER_PLANT, alpha2, flat_F, plants, states

import maglev_sym as ms
from maglev_sym.controllers import default_gains, get_controller
from maglev_sym.controllers.super_twisting import admissible_lipschitz, gains_for_bandwidth, lipschitz_bound
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.parameters import PlantParams

X0 = (0.4, 0.0, 5.4655)  # the sine's start at the equilibrium current (compare.py)
OK, SINGULAR, LOW_GAIN = 0, 3, 4
W = math.pi / 4  # the paper's sine: 0.4 + 0.1 sin(pi t / 4)


@pytest.fixture(scope="module")
def lib():
    return load_library()


def _law(x, z, ref, plant, gains, hp):
    """(u unclipped, z') of docs/SUPER_TWISTING.md, from h, p of the C's h_p."""
    k1, k2, lam1, lam2 = gains
    e = flat_F(x[None], plant[None])[0] - ref[:3]
    sigma = e[2] + lam2 * e[1] + lam1 * e[0]
    w = -k1 * math.sqrt(abs(sigma)) * math.copysign(1.0, sigma) + z
    v = ref[3] - lam2 * e[2] - lam1 * e[1] + w
    h, p = hp
    return (v - h) / p, -k2 * math.copysign(1.0, sigma)


def _gains(rng):
    return np.array([rng.uniform(0.5, 10), rng.uniform(0.5, 20), rng.uniform(0.5, 40),
                     rng.uniform(0.5, 20)])


def test_c_api_is_the_law_and_integrates_the_switching_when_not_clipped(lib):
    """Kills a wrong power of |sigma| (1 for 1/2), a sign error in w or z', z not added."""
    rng = np.random.default_rng(20)
    xs, ps = states(rng, 200), plants(rng, 200)
    for x, plant in zip(xs, ps):
        g, z = _gains(rng), rng.normal(0, 2.0)
        ref = np.concatenate([flat_F(x[None], plant[None])[0] + rng.normal(0, 0.3, 3),
                              [rng.uniform(-5, 5)]])
        u, zdot = _law(x, z, ref, plant, g, lib.call("h_p", x, plant))
        out = lib.call("super_twisting", np.append(x, z), ref, plant, g, [math.inf])
        assert out[1] == pytest.approx(u, rel=1e-9, abs=1e-9)
        assert out[0] == zdot


def test_anti_windup_stops_the_integrator_while_the_voltage_is_clipped(lib):
    """Kills an integrator that keeps running under the limit (windup)."""
    rng = np.random.default_rng(21)
    g = np.array(get_controller("super_twisting").gains_dataclass().as_array())
    n_clipped = n_free = 0
    for _ in range(300):
        x = np.array([rng.uniform(0.2, 0.8), rng.normal(0, 0.5), rng.uniform(3, 8)])
        ref = np.concatenate([flat_F(x[None], PAPER_PLANT[None])[0] + rng.normal(0, 0.05, 3),
                              [0.0]])
        z = rng.normal(0, 0.5)
        u, zdot = _law(x, z, ref, PAPER_PLANT, g, lib.call("h_p", x, PAPER_PLANT))
        umax = abs(u) * rng.choice([0.5, 2.0])
        out = lib.call("super_twisting", np.append(x, z), ref, PAPER_PLANT, g, [umax])
        if abs(u) > umax:
            n_clipped += 1
            assert out[1] == math.copysign(umax, u) and out[0] == 0.0
        else:
            n_free += 1
            assert out[1] == pytest.approx(u, rel=1e-9) and out[0] == zdot
    assert n_clipped > 50 and n_free > 50


def test_the_state_argument_has_the_plant_state_then_z(lib):
    f = lib.functions["super_twisting"]
    assert [i["name"] for i in f["inputs"]] == ["xa", "ref", "plant", "gains", "umax"]
    assert f["inputs"][0]["symbols"] == ["x1", "x2", "x3", "z_st"]
    assert f["outputs"] == ["z_stdot", "u"]
    assert lib.functions["super_twisting_surface"]["outputs"] == ["sigma", "sigma_dot", "V"]


@pytest.mark.parametrize("name", ["super_twisting", "super_twisting_surface",
                                  "stage_super_twisting"])
def test_status_codes_on_the_singular_set(lib, name):
    """sin x1 = 0 (zero air gap) is SINGULAR, x3 = 0 (p = 0) LOW_GAIN, nothing written
    (kills a missing gap or low-gain check in the new functions)."""
    g = get_controller("super_twisting").gains_dataclass().as_array()
    ref = [0.4, 0.0, 0.0, 0.0]
    extra = {"super_twisting": [PAPER_PLANT, g, [30.0]], "super_twisting_surface":
             [PAPER_PLANT, g], "stage_super_twisting": [PAPER_PLANT, PAPER_PLANT, g, [30.0]]}
    for xa, want in (([0.0, 0.1, 5.0, 0.2], SINGULAR), ([math.pi, 0.0, 5.0, 0.0], SINGULAR),
                     ([0.4, 0.1, 0.0, 0.0], LOW_GAIN), ([0.4, 0.1, 1e-300, 0.0], LOW_GAIN),
                     ([0.4, 0.1, 5.0, 0.3], OK)):
        s, out = lib.call_status(name, np.array(xa), np.array(ref),
                                 *map(np.asarray, extra[name]), fill=-7.0)
        assert s == want, (xa, s)
        if s != OK:
            assert np.all(out == -7.0)


CASES = [  # (model error of the controller, sample period)
    ({"m": 0.05, "R": -0.03}, None),
    ({"Ce": -0.05, "L": 0.04}, 2e-3),
]


@pytest.mark.parametrize("error,ts", CASES)
def test_generated_simulator_equals_the_python_twin_with_model_errors(error, ts):
    """Kills a twin or a simulator that drops z, integrates it with the wrong stage, or
    runs the anti-windup differently (u_max = 20 V: the limit is reached)."""
    kw = dict(x0=X0, t_final=1.0, dt=1e-3, controller_params=PlantParams().perturbed(**error),
              u_max=20.0, sample_period=ts)
    c = ms.simulate("super_twisting", "sine", backend="c", **kw)
    py = ms.simulate("super_twisting", "sine", backend="python", **kw)
    assert c.status == py.status == "completed"
    assert c.x.shape == (1001, 3)  # the plant's columns: z is not logged
    assert np.max(np.abs(c.x - py.x)) < 1e-11
    assert np.max(np.abs(c.u - py.u)) < 1e-9
    assert np.max(np.abs(c.u)) == 20.0


def _sigma(res, lam1, lam2):
    """sigma = e3 + lambda2 e2 + lambda1 e1 along a logged run (exact model, paper sine)."""
    F = flat_F(res.x, PAPER_PLANT)
    t = res.t
    r = np.column_stack([0.4 + 0.1 * np.sin(W * t), 0.1 * W * np.cos(W * t),
                         -0.1 * W**2 * np.sin(W * t)])
    e = F - r
    return e[:, 2] + lam2 * e[:, 1] + lam1 * e[:, 0]


def test_sigma_reaches_zero_and_the_input_does_not_chatter():
    """Second-order sliding: |sigma| <= 1e-5 rad/s^2 from t = 0.5 s on (from -0.157), and a
    continuous u: total variation per second under a fifth of the paper's sliding mode and
    no step-to-step jump above 0.05 V (its sign(sigma) jumps by ~7.7 V).  Kills the
    mutant sign(sigma) for |sigma|^(1/2) sign(sigma) in the law (a first-order, chattering
    law; run on the regenerated C, it fails here and in the C API test)."""
    st = ms.simulate("super_twisting", "sine", x0=X0, t_final=16.0, dt=1e-3)
    sl = ms.simulate("sliding", "sine", x0=X0, t_final=16.0, dt=1e-3)
    assert st.completed and sl.completed
    s = _sigma(st, 1.0, 2.0)
    assert abs(s[0]) > 0.1  # it has to get there
    assert np.max(np.abs(s[st.t >= 0.5])) < 1e-5
    tv = {k: np.sum(np.abs(np.diff(r.u))) / r.t[-1] for k, r in (("st", st), ("sl", sl))}
    assert tv["st"] < tv["sl"] / 5
    assert np.max(np.abs(np.diff(st.u))) < 0.05 < 1.0 < np.max(np.abs(np.diff(sl.u)))


def _tail_rms(res):
    tail = res.t >= 8.0 - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


@pytest.mark.parametrize("rel", [0.05, -0.05])
def test_the_integral_rejects_an_inductance_error(rel):
    """L +-5 %, |u| <= 30 V: tail RMS < 1e-4 rad, and a quarter or less of the same law
    without its integral (k2 = 1e-9: 3.7e-4 and 5.2e-4 rad measured).  Kills z' = 0."""
    G = get_controller("super_twisting").gains_dataclass
    kw = dict(x0=X0, t_final=16.0, dt=1e-3, u_max=30.0,
              controller_params=PlantParams().perturbed(L=rel))
    with_z = ms.simulate("super_twisting", "sine", **kw)
    without = ms.simulate("super_twisting", "sine", gains=G(k2=1e-9), **kw)
    assert with_z.completed and without.completed
    assert _tail_rms(with_z) < 1e-4 and 4 * _tail_rms(with_z) < _tail_rms(without)


@pytest.mark.parametrize("name,rel", [("Ce", 0.05), ("m", -0.05), ("Ce", -0.05)])
def test_an_F3_bias_leaves_the_surface_offset_at_the_scaled_bandwidth(name, rel):
    """Ce / m +-5 % at the scaled omega = 5.5: the tail mean of e1 is -+eps alpha2 cos 0.4 /
    lambda1 within 5 % (the model's sigma is driven to zero, its e3 is biased), so the
    target 1e-3 rad is missed by a factor ~8: the documented limit of this baseline
    (kills a surface built from the plant's true F3, or the bias divided by lambda2)."""
    g = gains_for_bandwidth(5.5)
    res = ms.simulate("super_twisting", "sine", x0=X0, t_final=16.0, dt=1e-3, u_max=30.0,
                      gains=get_controller("super_twisting").gains_dataclass(*g),
                      controller_params=PlantParams().perturbed(**{name: rel}))
    assert res.completed
    tail = res.t >= 8.0 - 1e-12
    mean_e1 = float(np.mean(res.x[tail, 0] - res.x1_ref[tail]))
    sign = {"Ce": -1.0, "m": 1.0}[name]
    predicted = sign * rel * alpha2(PAPER_PLANT) * math.cos(0.4) / g[2]
    assert mean_e1 == pytest.approx(predicted, rel=0.05)
    assert _tail_rms(res) > 5e-3


def test_gain_rule_and_its_refusals():
    """The rule's numbers (beam: L = 1.5, k1 = 2 sqrt(1.5), k2 = 3) are the declared
    defaults, the ball's are the rule at omega = 20, beta = 1 mm, and the gains certify
    more than the stated L (margin); bad input is a ValueError."""
    from maglev_sym.plants import get_plant

    G = get_controller("super_twisting").gains_dataclass
    assert G().as_array() == pytest.approx(gains_for_bandwidth(1.0))
    assert lipschitz_bound(1.0) == 1.5 and G().k2 == 3.0
    ball = default_gains("super_twisting", get_plant("levitated_ball"))
    assert ball.as_array() == pytest.approx(gains_for_bandwidth(20.0, 0.001))
    for w in (1.0, 5.5, 20.0):
        k1, k2, _, _ = gains_for_bandwidth(w)
        assert admissible_lipschitz(k1, k2) > lipschitz_bound(w)
    for bad in (0.0, -1.0, math.nan, math.inf, "1"):
        with pytest.raises(ValueError, match="omega"):
            gains_for_bandwidth(bad)
    with pytest.raises(ValueError, match="beta"):
        gains_for_bandwidth(1.0, -1.0)
    with pytest.raises(ValueError, match="k1"):
        admissible_lipschitz(0.0, 1.0)


def test_the_ball_tracks_with_its_defaults():
    """The levitated ball's generated super_twisting completes its sine with the
    declared defaults (kills ball defaults outside the design, e.g. metres as millimetres)."""
    res = ms.simulate("super_twisting", "sine", plant="levitated_ball", t_final=4.0, dt=1e-4)
    assert res.completed
    tail = res.t >= 2.0
    assert np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)) < 1e-6
