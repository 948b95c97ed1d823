"""Holes found by ``make mutation`` (docs/MUTATION.md): the voltage limit with continuous-time
control, and a Bezier reference that does not start at t = 0.

* Every voltage-limited run of the suite used a zero-order hold, whose limit is applied
  by the checked API; the fused RK4 stage of continuous-time control applies its own
  (``spec.stage_outputs``).  Swapping the branches of its Piecewise (limit never applied)
  survived.  Killed here: the limit must hold at every logged step, be reached, and the
  trajectory must equal the Python twin's, which clips in its own code.
* Every Bezier reference of the suite had t_i = 0, so ``t - t_i -> t + t_i`` survived.
  Killed here: the C reference with t_i != 0 against the formula typed in by hand
  (``tests/independent.py``), through the API function and through the simulator's log.
"""

from __future__ import annotations

import numpy as np
import pytest
from independent import bezier_reference

from maglev_sym.runtime.parameters import BezierReference
from maglev_sym.runtime.simulation import simulate

X0 = (0.4, 0.5, 5.4655)  # off the sliding surface: the unlimited input reaches ~ 37 V


@pytest.mark.parametrize("controller", ["sliding", "nested"])
def test_voltage_limit_with_continuous_time_control(controller):
    """Kills a fused stage that ignores u_max (Piecewise branches swapped, clip inverted)."""
    free = simulate(controller, "sine", X0, t_final=2.0, dt=1e-3)
    limit = 0.8 * free.metrics["max_abs_u"]
    kw = dict(t_final=2.0, dt=1e-3, u_max=limit)
    c = simulate(controller, "sine", X0, **kw)
    assert c.completed, c.status
    assert np.max(np.abs(c.u)) <= limit
    assert np.sum(np.abs(c.u) == limit) >= 1  # the limit is active
    p = simulate(controller, "sine", X0, backend="python", **kw)
    assert p.status == c.status and len(p.t) == len(c.t)
    assert np.max(np.abs(c.x - p.x)) < 1e-9
    assert np.max(np.abs(c.x - free.x)) > 1e-4  # the limit changes the run


def test_bezier_with_a_late_start_matches_the_formula(lib):
    """Kills ``t - t_i -> t + t_i`` (and t_i, t_f mixed up) in the reference."""
    b = BezierReference(x_i=0.1, x_f=0.5, t_i=1.5, t_f=4.0)
    t = np.linspace(0.0, 5.0, 501)
    want = bezier_reference(t, b.x_i, b.x_f, b.t_i, b.t_f)
    got, _ = lib.batch("ref_bezier", t.reshape(-1, 1), b.as_array())
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    res = simulate("sliding", "bezier", (0.1, 0.0, 2.9), t_final=5.0, dt=1e-3,
                   reference_params=b)
    assert len(res.t) > 1000
    ref = bezier_reference(res.t, b.x_i, b.x_f, b.t_i, b.t_f)[:, 0]
    np.testing.assert_allclose(res.x1_ref, ref, rtol=1e-12, atol=1e-12)
