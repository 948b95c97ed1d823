"""nested_integral: the controller with an internal state (z' = e1), through the C.

* the checked C API ``maglev_nested_integral(xa, ref, plant, gains, umax, out)`` with
  xa = (x, z) and out = (z', u), against the law written again here in numpy (Teel's
  coordinates, three nested saturations, the linearizing input from ``maglev_h_p``);
* anti-windup: z' = e1 while the voltage is within the limit, z' = 0 while clipped;
* the generated simulator against the Python twin with model errors (controller
  parameters != plant parameters), in continuous time and under a zero-order hold
  (the state integrated by RK4 with the plant, resp. forward Euler at the samples);
* integral action: under a model error the nested controller keeps a steady error that
  nested_integral removes (the issue's target, measured on the sine from the
  equilibrium current with |u| <= 30 V).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sampling import PAPER_PLANT, flat_F, plants, states

import maglev_sym as ms
from maglev_sym.controllers import get_controller
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.parameters import PlantParams

T4 = np.array([[1.0, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]])
X0 = (0.4, 0.0, 5.4655)  # the sine's start at the equilibrium current (compare.py)


@pytest.fixture(scope="module")
def lib():
    return load_library()


def _law(x, z, ref, plant, gains, hp):
    """u (unclipped) of docs/NESTED_INTEGRAL.md, from h, p of the C's h_p."""
    K, alpha, beta, gamma, w = gains
    e = flat_F(x[None], plant[None])[0] - ref[:3]
    y = T4 @ np.array([w * z, e[0], e[1] / w, e[2] / w**2])
    s1 = np.clip(y[0], -gamma, gamma)
    s2 = np.clip(y[1] + s1, -beta, beta)
    s3 = K * np.clip((y[2] + s2) / K, -alpha, alpha)
    v = w**3 * (-y[3] - s3)
    h, p = hp
    return (ref[3] + v - h) / p, e[0]


def _gains(rng):
    gamma = rng.uniform(0.05, 1.0)
    beta = 2 * gamma * rng.uniform(1.01, 3)
    K = rng.uniform(0.3, 3)
    return np.array([K, 2 * beta / K * rng.uniform(1.01, 3), beta, gamma, rng.uniform(0.5, 8)])


def test_c_api_is_the_law_and_integrates_the_error_when_not_clipped(lib):
    rng = np.random.default_rng(10)
    xs, ps = states(rng, 200), plants(rng, 200)
    for x, plant in zip(xs, ps):
        g = _gains(rng)
        z = rng.normal(0, 0.5)
        ref = np.concatenate([flat_F(x[None], plant[None])[0] + rng.normal(0, 0.3, 3),
                              [rng.uniform(-5, 5)]])
        u, e1 = _law(x, z, ref, plant, g, lib.call("h_p", x, plant))
        out = lib.call("nested_integral", np.append(x, z), ref, plant, g, [math.inf])
        assert out[1] == pytest.approx(u, rel=1e-9, abs=1e-9)
        assert out[0] == pytest.approx(e1, rel=1e-12, abs=1e-15)


def test_anti_windup_stops_the_integrator_while_the_voltage_is_clipped(lib):
    rng = np.random.default_rng(11)
    g = np.array(get_controller("nested_integral").gains_dataclass().as_array())
    n_clipped = n_free = 0
    for _ in range(300):
        x = np.array([rng.uniform(0.2, 0.8), rng.normal(0, 0.5), rng.uniform(3, 8)])
        ref = np.concatenate([flat_F(x[None], PAPER_PLANT[None])[0] + rng.normal(0, 0.05, 3),
                              [0.0]])
        z = rng.normal(0, 0.02)
        u, e1 = _law(x, z, ref, PAPER_PLANT, g, lib.call("h_p", x, PAPER_PLANT))
        umax = abs(u) * rng.choice([0.5, 2.0])
        out = lib.call("nested_integral", np.append(x, z), ref, PAPER_PLANT, g, [umax])
        if abs(u) > umax:
            n_clipped += 1
            assert out[1] == math.copysign(umax, u) and out[0] == 0.0
        else:
            n_free += 1
            assert out[1] == pytest.approx(u, rel=1e-9) and out[0] == e1
    assert n_clipped > 50 and n_free > 50


def test_the_state_argument_has_the_plant_state_then_z(lib):
    f = lib.functions["nested_integral"]
    assert [i["name"] for i in f["inputs"]] == ["xa", "ref", "plant", "gains", "umax"]
    assert f["inputs"][0]["symbols"] == ["x1", "x2", "x3", "z1"]
    assert f["outputs"] == ["z1dot", "u"]  # u last, as in every function with a limit
    stage = lib.functions["stage_nested_integral"]
    assert stage["outputs"] == ["xdot1", "xdot2", "xdot3", "z1dot", "u"]


CASES = [  # (model error of the controller, sample period)
    ({"m": 0.05, "R": -0.03}, None),
    ({"Ce": -0.05, "L": 0.04}, 2e-3),
]


@pytest.mark.parametrize("error,ts", CASES)
def test_generated_simulator_equals_the_python_twin_with_model_errors(error, ts):
    # u_max = 20 V: the voltage is clipped during the first second, so the anti-windup
    # (z' = 0 while clipped) is exercised in both simulators
    kw = dict(x0=X0, t_final=1.0, dt=1e-3, controller_params=PlantParams().perturbed(**error),
              u_max=20.0, sample_period=ts)
    c = ms.simulate("nested_integral", "sine", backend="c", **kw)
    py = ms.simulate("nested_integral", "sine", backend="python", **kw)
    assert c.status == py.status == "completed"
    assert c.x.shape == (1001, 3)  # the plant's columns: z is not logged
    assert np.max(np.abs(c.x - py.x)) < 1e-11
    assert np.max(np.abs(c.u - py.u)) < 1e-9
    assert np.max(np.abs(c.u)) == 20.0  # the limit is reached: the anti-windup runs
    # z(0) = 0: the first input is the law at z = 0 (the C API, evaluated here)
    lib = load_library()
    ref0 = lib.call("ref_sine", [0.0], ms.SineReference().as_array())
    u0 = lib.call("nested_integral", np.append(X0, 0.0), ref0,
                  PlantParams().perturbed(**error).as_array(),
                  get_controller("nested_integral").gains_dataclass().as_array(), [20.0])[1]
    assert c.u[0] == u0


def _tail_rms(res):
    tail = res.t >= 8.0 - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


@pytest.mark.parametrize("ts", [None, 5e-3])
def test_integral_action_removes_the_steady_error_of_a_model_error(ts):
    kw = dict(x0=X0, t_final=16.0, dt=1e-3, u_max=30.0, sample_period=ts,
              controller_params=PlantParams().perturbed(R=-0.05))
    w = get_controller("nested_integral").gains_dataclass().omega
    ni = ms.simulate("nested_integral", "sine", **kw)
    ne = ms.simulate("nested", "sine", omega=w, **kw)  # the same bandwidth, no integrator
    assert ni.completed and ne.completed
    assert _tail_rms(ni) < 1e-3 < _tail_rms(ne)
    assert _tail_rms(ne) > 10 * _tail_rms(ni)
