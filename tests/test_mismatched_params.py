"""Continuous-time closed loops whose controller model differs from the plant (issue 15).

Every other continuous-time case runs with ``controller_params == params``, so the C
simulator's two parameter vectors (``plant_sim`` integrates the plant, ``plant_ctrl``
feeds the controller) could be swapped, or one used for both, without any test failing.
Here the controller's model is wrong on purpose and the C trajectory is checked against

* an independent integration: scipy's DOP853 on the plant (1) typed in by hand
  (``tests/independent.py``) with the *true* parameters, the input evaluated through the
  C API (``maglev_nested``) with the *controller's* parameters and the analytic
  reference: no code of the simulator is shared;
* the Python twin (``backend="python"``), step by step, for both controllers, with
  continuous-time control and with a zero-order hold.

Mutants killed: plant_sim and plant_ctrl swapped anywhere in the generated simulator
(the run with the roles swapped is asserted to differ from the right one by far more
than the tolerances), the nominal kernel used although the parameters differ, the
mismatched kernel reading one vector for the other, wrong RK4 or energy weights in the
loops of the mismatched kernels (which no nominal-parameter test runs).
"""

from __future__ import annotations

import numpy as np
import pytest
from independent import angular_acceleration, plant_rhs, sine_reference
from model_errors import MODEL_ALL, MODEL_ALL_EXACT_L
from scipy.integrate import solve_ivp

from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SineReference, SlidingGains
from maglev_sym.runtime.simulation import simulate

P = PAPER_PLANT
#: controller models that differ from the plant; chosen so that the runs complete
#: (the nested controller loses the current at a few per cent of error in R, L or Ce)
MODEL_J = P.replace(J=1.05 * P.J)
MODEL_CE = P.replace(Ce=1.01 * P.Ce)
#: the same errors with the inductance exact: the exact_l kernels (MODEL_J and MODEL_CE
#: are exact_l too: their L is the plant's)
#: an inductance error alone, small enough for the nested law to keep the current: the
#: only way into the nested law's general kernel (stage_nested, model 0: L != L_c), where
#: a mutant w = q[3] * x3^2 -> q[3] / x3^2 survived make mutation before this case
MODEL_L = P.replace(L=1.002 * P.L)
X0_SINE = (0.4, 0.0, 5.4655)
X0_BEZIER = (-0.1, 0.0, 1.4563)
SIL_TOL = 1e-9  # C vs Python twin, as in test_simulation.py


def _max_diff(a, b) -> float:
    """x, u and the energy int u^2 dt (relative), as in test_simulation.py."""
    assert a.status == b.status and len(a.t) == len(b.t)
    return max(np.max(np.abs(a.x - b.x)), 1e-2 * np.max(np.abs(a.u - b.u)),
               np.max(np.abs(a.energy - b.energy)) / max(1.0, abs(a.energy[-1])))


@pytest.mark.parametrize("model", [MODEL_J, MODEL_CE], ids=["J", "Ce"])
def test_C_nested_with_model_error_matches_independent_scipy_integration(lib, model):
    """Kills plant_sim/plant_ctrl swaps: DOP853 on hand-written (1), u from the C API."""
    g, s = NestedGains(), SineReference()
    t_final = 5.0
    res = simulate("nested", "sine", X0_SINE, t_final=t_final, dt=1e-3, controller_params=model)
    assert res.completed, res.status
    P_ctrl, G = model.as_array(), g.as_array()

    calls = [0]

    def rhs(t, x):
        # DOP853 needs ~ 430 evaluations here; a broken controller makes the problem stiff
        # and the integration crawl: fail fast instead (a mutant then fails, not times out)
        calls[0] += 1
        assert calls[0] < 20_000, "the independent integration does not converge"
        r = sine_reference(t, s.c, s.a, s.w)[0]
        u = lib.call("nested", x, r, P_ctrl, G)[0]
        return plant_rhs(x, u, P)

    t_eval = np.linspace(0.0, t_final, 11)
    sol = solve_ivp(rhs, (0.0, t_final), X0_SINE, method="DOP853", rtol=1e-11, atol=1e-11,
                    t_eval=t_eval)
    assert sol.success
    idx = np.searchsorted(res.t, t_eval - 1e-12)
    err = np.max(np.abs(res.x[idx] - sol.y.T))
    assert err < 1e-7  # RK4 at dt = 1 ms (test_simulation: 1e-8 without model error)
    # the energy int u^2 dt against the trapezoidal rule on the logged input (smooth u:
    # the rules differ by O(dt^2)); kills wrong RK4 energy weights of the mismatched loop
    trap = np.concatenate([[0.0], np.cumsum(np.diff(res.t) * (res.u[1:]**2 + res.u[:-1]**2) / 2)])
    assert np.max(np.abs(res.energy - trap)) < 1e-5 * res.energy[-1]
    # the test can fail: the same run with the roles of the two vectors swapped is far off
    swapped = simulate("nested", "sine", X0_SINE, t_final=t_final, dt=1e-3, params=model,
                       controller_params=P)
    k = min(len(swapped.t), len(res.t))
    assert np.max(np.abs(swapped.x[:k] - res.x[:k])) > 1e3 * max(err, 1e-9)


CASES = [("nested", "sine", X0_SINE, MODEL_J, {}),
         ("nested", "bezier", X0_BEZIER, MODEL_CE, {}),
         ("nested", "sine", X0_SINE, MODEL_L, {}),
         ("sliding", "sine", X0_SINE, MODEL_ALL, {}),
         # to 2.5 s: x1 crosses 0 at ~2.56 s, a singular crossing with L_c = L / 1.05
         # (zero_air_gap since the regular form of the crossing, docs/C_CONTRACT.md)
         ("sliding", "bezier", X0_BEZIER, MODEL_ALL, dict(t_final=2.5)),
         ("sliding", "sine", X0_SINE, MODEL_ALL, dict(sample_period=2e-3, u_max=40.0)),
         # the exact_l kernels of the sliding law (pre_sliding_exl(plant_sim, plant_ctrl)
         # swapped survived make mutation before these cases were here)
         ("sliding", "sine", X0_SINE, MODEL_ALL_EXACT_L, {}),
         ("sliding", "bezier", X0_BEZIER, MODEL_ALL_EXACT_L, dict(t_final=2.5))]


@pytest.mark.parametrize("controller,reference,x0,model,mode", CASES)
def test_C_with_model_error_matches_python_twin(controller, reference, x0, model, mode):
    """Kills plant_sim/plant_ctrl swaps in every loop of the generated simulator
    (continuous-time and sampled), checked against the twin, which takes them by name."""
    kw = {**dict(t_final=4.0, dt=1e-3, controller_params=model), **mode}
    c = simulate(controller, reference, x0, backend="c", **kw)
    p = simulate(controller, reference, x0, backend="python", **kw)
    assert c.completed, c.status
    assert _max_diff(c, p) <= SIL_TOL
    base = {**dict(t_final=4.0, dt=1e-3), **mode}
    nominal = simulate(controller, reference, x0, **base)
    swapped = simulate(controller, reference, x0, params=model, controller_params=P, **base)
    for other in (nominal, swapped):  # the model error matters, so a swap cannot hide
        k = min(len(other.t), len(c.t))
        assert np.max(np.abs(other.x[:k] - c.x[:k])) > 1e-4


def test_sliding_with_model_error_leaves_the_reaching_law():
    """With a wrong model sigma' = -W sign(sigma) no longer holds exactly: a simulator that
    ignored ``controller_params`` would still follow the line (kills 'plant_ctrl unused')."""
    g, s = SlidingGains(), SineReference()
    x0 = (0.4, 0.5, 5.4655)
    res = simulate("sliding", "sine", x0, t_final=0.3, dt=1e-4, controller_params=MODEL_ALL)
    assert res.completed
    r = sine_reference(res.t, s.c, s.a, s.w)
    sigma = (angular_acceleration(res.x, P) - r[:, 2] + g.lambda2 * (res.x[:, 1] - r[:, 1])
             + g.lambda1 * (res.x[:, 0] - r[:, 0]))
    line = sigma[0] - g.W * np.sign(sigma[0]) * res.t
    assert np.max(np.abs(sigma - line)) > 1e-3 * abs(sigma[0])
