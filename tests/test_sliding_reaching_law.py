"""The sliding-mode closed loop obeys its reaching law sigma' = -W sign(sigma) (issue 15).

sigma = e3 + lambda2 e2 + lambda1 e1 is computed here *independently*, from the logged
state with the plant (1) typed in by hand (``tests/independent.py``) and the analytic
sine reference; nothing comes from the derivation.  Along the generated C closed loop
(continuous-time control, no model error) the law makes sigma a straight line of slope
-W sign(sigma(0)) until it reaches 0, after which it stays in a band of width O(W dt).

Mutants killed: the sign of any term of v_sm (e.g. +lambda1 e2 instead of -lambda1 e2:
sigma' gains 2 lambda1 e2, the line bends), lambda1 and lambda2 swapped in the law or in
the surface, the sign of W sign(sigma), a wrong surface in the C certificate
``maglev_sliding_surface`` (its sigma is compared with the independent one), and a
wrong derivative in the certificate (its sigma_dot must equal -W sign(sigma)).
"""

from __future__ import annotations

import numpy as np
import pytest
from independent import angular_acceleration, jerk, sine_reference

from maglev_sym.runtime.parameters import PAPER_PLANT, SineReference, SlidingGains
from maglev_sym.runtime.simulation import simulate

DT = 1e-4
#: starts off the surface (x2(0) = 0.5 rad/s: sigma(0) ~ 10), so the reaching phase lasts
#: ~0.5 s at W = 20
X0 = (0.4, 0.5, 5.4655)
GAINS = [SlidingGains(), SlidingGains(W=12.0, lambda1=16.0, lambda2=10.0)]


def _sigma_independent(res, gains: SlidingGains) -> tuple[np.ndarray, np.ndarray]:
    """sigma along a run from its state (plant (1) by hand) and the analytic reference."""
    s = SineReference()
    r = sine_reference(res.t, s.c, s.a, s.w)
    e1 = res.x[:, 0] - r[:, 0]
    e2 = res.x[:, 1] - r[:, 1]
    e3 = angular_acceleration(res.x, PAPER_PLANT) - r[:, 2]
    return e3 + gains.lambda2 * e2 + gains.lambda1 * e1, r


@pytest.mark.parametrize("gains", GAINS, ids=["paper", "other"])
def test_sigma_falls_on_the_line_of_slope_minus_W_then_stays_on_the_surface(gains):
    """Kills sign/term mutants of the law: reaching phase exact, sliding phase in a band."""
    res = simulate("sliding", "sine", X0, t_final=1.5, dt=DT, gains=gains)
    assert res.completed, res.status
    sigma, _ = _sigma_independent(res, gains)
    s0 = sigma[0]
    assert abs(s0) > 3.0  # the scenario must start well off the surface
    t_reach = abs(s0) / gains.W
    assert t_reach < 1.0
    reaching = res.t < t_reach - 10 * DT
    line = s0 - gains.W * np.sign(s0) * res.t
    # exact line up to the RK4 error of the state (smooth dynamics away from sigma = 0;
    # measured: 1e-14 relative)
    assert np.max(np.abs(sigma[reaching] - line[reaching])) < 1e-10 * abs(s0)
    # after the reaching time sigma stays within a few W dt of the surface
    sliding = res.t > t_reach + 10 * DT
    assert sliding.sum() > 1000
    assert np.max(np.abs(sigma[sliding])) < gains.W * DT  # measured: 0.5 W dt


@pytest.mark.parametrize("gains", GAINS, ids=["paper", "other"])
def test_C_surface_certificate_equals_independent_sigma_and_reaching_law(lib, gains):
    """Kills mutants of the certificate: wrong sigma or sigma_dot in maglev_sliding_surface."""
    res = simulate("sliding", "sine", X0, t_final=1.5, dt=DT, gains=gains)
    sigma, r = _sigma_independent(res, gains)
    out, _ = lib.batch("sliding_surface", res.x, r, PAPER_PLANT.as_array(), gains.as_array())
    scale = np.abs(res.x[:, 1]) * gains.lambda2 + 10.0  # size of the terms that cancel
    np.testing.assert_array_less(np.abs(out[:, 0] - sigma), 1e-10 * scale)
    away = np.abs(sigma) > 1e-6
    assert away.sum() > 1000
    np.testing.assert_allclose(out[away, 1], -gains.W * np.sign(sigma[away]), rtol=0,
                               atol=1e-8 * gains.W)


def test_reaching_law_holds_at_random_states_through_the_C_controller(lib, rng):
    """sigma' = -W sign(sigma) at random states: plant (1) by hand, u from maglev_sliding.

    Kills mutants of the law that the trajectory tests might not excite (terms that vanish
    on the simulated path): sigma' is computed by the chain rule from the hand-written
    plant, e1' = e2, e2' = e3, e3' = d/dt x1'' - y*''', with d/dt x1'' from (1).
    """
    p = PAPER_PLANT
    g = SlidingGains(W=15.0, lambda1=30.0, lambda2=11.0)
    n = 500
    x = np.column_stack([rng.uniform(0.2, 1.0, n), rng.uniform(-2, 2, n), rng.uniform(1, 8, n)])
    r = np.column_stack([rng.uniform(0, 0.6, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n),
                         rng.uniform(-3, 3, n)])
    u, _ = lib.batch("sliding", x, r, p.as_array(), g.as_array())
    u = u[:, 0]
    x1, x2, x3 = x.T
    a1 = p.Ce / (p.J * p.l**2)
    acc = angular_acceleration(x, p)
    e1, e2, e3 = x1 - r[:, 0], x2 - r[:, 1], acc - r[:, 2]
    sigma = e3 + g.lambda2 * e2 + g.lambda1 * e1
    sigma_dot = (jerk(x, u, p) - r[:, 3]) + g.lambda2 * e3 + g.lambda1 * e2
    away = np.abs(sigma) > 1e-3
    scale = np.abs(2 * a1 * x3 * (u - p.R * x3) / p.L / np.sin(x1) ** 2) + 100.0
    np.testing.assert_array_less(np.abs(sigma_dot[away] + g.W * np.sign(sigma[away])),
                                 1e-9 * scale[away])
