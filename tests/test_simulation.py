"""Closed-loop simulation: C vs Python (SIL), RK4 order, solve_ivp, admissible set, Lyapunov."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from maglev_sym.controllers import controllers
from maglev_sym.paper import printed as paper
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SineReference
from maglev_sym.runtime.simulation import simulate
from maglev_sym.runtime.twin import lambdified
from maglev_sym.studies.experiments import equilibrium_current

SIL_TOL = 1e-9  # max abs difference C vs Python trajectory over 10 s (issue contract)
X0_SINE_EQ = (0.4, 0.0, equilibrium_current(0.4))
X0_RR_EQ = (-0.1, 0.0, equilibrium_current(-0.1))


def _max_diff(a, b):
    assert a.status == b.status
    assert len(a.t) == len(b.t)
    return max(np.max(np.abs(a.x - b.x)), np.max(np.abs(a.u - b.u)) * 1e-2,
               np.max(np.abs(a.energy - b.energy)) / max(1.0, abs(a.energy[-1])))


# Well-posed cases. The Bezier reference crosses x1 = 0; with continuous-time control the
# crossing is removable, with a zero-order hold it is not (the held voltage cannot zero the
# current exactly at the crossing, the force ~ x3^2/sin^2 x1 diverges), so ZOH is run on
# the sinusoid, which stays at x1 > 0.
CASES = [("sine", X0_SINE_EQ, {}), ("bezier", X0_RR_EQ, {}),
         ("sine", X0_SINE_EQ, dict(sample_period=5e-3)),
         ("sine", X0_SINE_EQ, dict(sample_period=2e-3, u_max=30.0))]


@pytest.mark.parametrize("controller", ["nested", "sliding"])
@pytest.mark.parametrize("reference,x0,mode", CASES)
def test_c_matches_python_step_by_step(controller, mode, reference, x0):
    kw = dict(t_final=10.0, dt=1e-3, **mode)
    c = simulate(controller, reference, x0, backend="c", **kw)
    p = simulate(controller, reference, x0, backend="python", **kw)
    assert c.completed, c.status
    assert _max_diff(c, p) <= SIL_TOL
    assert np.array_equal(c.t, p.t)
    np.testing.assert_allclose(c.x1_ref, p.x1_ref, rtol=0, atol=1e-12)


def test_rk4_convergence_order_is_four():
    """Smooth case: unsaturated nested loop from 0.05 rad below the reference."""
    x0 = (0.35, 0.0, equilibrium_current(0.35))
    steps = (1.6e-2, 8e-3, 4e-3, 2e-3)  # coarse enough to stay above round-off
    finals = []
    for dt in steps:
        r = simulate("nested", "sine", x0, t_final=3.2, dt=dt)
        assert r.completed
        finals.append(r.x[-1])
    d = [np.linalg.norm(finals[i] - finals[i + 1]) for i in range(len(steps) - 1)]
    orders = [math.log2(d[i] / d[i + 1]) for i in range(len(d) - 1)]
    assert all(3.7 < o < 4.3 for o in orders), orders


def test_rk4_agrees_with_solve_ivp_on_a_well_posed_case():
    fns = lambdified()
    P, G = list(PAPER_PLANT.as_array()), list(NestedGains().as_array())
    S = list(SineReference().as_array())

    def rhs(t, x):
        r = fns["sine"]([t], S)
        u = fns["nested"](list(x), r, P, G)[0]  # (u, gap, p)
        return fns["plant"](list(x), [u], P)[:3]  # (xdot1..3, gap)

    sol = solve_ivp(rhs, (0.0, 5.0), X0_SINE_EQ, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0, 5, 11))
    res = simulate("nested", "sine", X0_SINE_EQ, t_final=5.0, dt=1e-3)
    idx = np.searchsorted(res.t, sol.t - 1e-12)
    assert np.max(np.abs(res.x[idx] - sol.y.T)) < 1e-8


def test_paper_initial_state_leaves_admissible_set_where_current_crosses_zero():
    res = simulate("nested", "bezier", paper.SECTION4["x0_rest_to_rest"], t_final=10.0)
    assert res.status == "zero_current" and res.status_code == 4
    assert 1.0 < res.t_stop < 1.3
    # nothing after the stop is reported: the current never changed sign in the result
    assert np.all(res.x[:, 2] > 0)
    assert res.t[-1] <= res.t_stop
    # the same stop, independently, in the Python simulator and with a 10x finer step
    py = simulate("nested", "bezier", paper.SECTION4["x0_rest_to_rest"], t_final=10.0,
                  backend="python")
    assert py.status == res.status and py.t_stop == pytest.approx(res.t_stop, abs=1e-12)
    fine = simulate("nested", "bezier", paper.SECTION4["x0_rest_to_rest"], t_final=10.0, dt=1e-4)
    assert fine.status == "zero_current" and abs(fine.t_stop - res.t_stop) < 1e-3


def test_start_on_singular_set_stops_at_time_zero():
    res = simulate("nested", "sine", (0.0, 0.0, 0.5), t_final=1.0)
    assert res.status == "zero_air_gap" and res.t_stop == 0.0 and len(res.t) == 0


def test_crossing_x1_zero_is_not_a_stop_when_the_controller_stays_defined():
    res = simulate("nested", "bezier", X0_RR_EQ, t_final=10.0)
    assert res.completed
    assert np.any(res.x[:, 0] < 0) and np.any(res.x[:, 0] > 0)
    assert res.metrics["final_error"] < 1e-4


def test_sampled_data_and_voltage_limit_are_applied():
    res = simulate("nested", "sine", X0_SINE_EQ, t_final=2.0, sample_period=1e-2, u_max=25.0)
    assert np.max(np.abs(res.u)) <= 25.0
    # zero-order hold: u constant over each period of 10 steps
    u = res.u[:-1].reshape(-1, 10)
    assert np.all(u == u[:, :1])


@pytest.mark.parametrize("bad", [dict(dt=0.0), dict(t_final=1.0005), dict(sample_period=1.5e-3),
                                 dict(u_max=-1.0), dict(x0=(0.1, math.nan, 1.0)),
                                 dict(controller="pid"), dict(reference="step"),
                                 dict(backend="matlab")])
def test_bad_arguments_raise_value_error(bad):
    kw = dict(controller="nested", reference="sine", x0=X0_SINE_EQ, t_final=1.0)
    kw.update(bad)
    with pytest.raises(ValueError):
        simulate(**kw)


def _lyapunov_along(res, gains):
    lib = load_library()
    refs = lib.batch("ref_sine", res.t.reshape(-1, 1), SineReference().as_array())[0]
    L, _ = lib.batch("nested_lyapunov", res.x, refs, PAPER_PLANT.as_array(), gains.as_array())
    return L  # columns q1 q2 q3 V1 V2 V3 V V1dot V2dot V3dot Vdot


@pytest.mark.parametrize("gains,x3_0", [(NestedGains(0.5, 3.0, 0.75, 1.0), 6.5),
                                        (NestedGains(0.25, 3.0, 0.375, 2.0), 7.5)])
def test_lyapunov_decrease_along_simulated_trajectory(gains, x3_0):
    """Starts with too much current, so the scaled q3 starts above alpha K."""
    g, omega = gains, gains.omega
    res = simulate("nested", "sine", (0.4, 0.0, x3_0), t_final=16.0, gains=g)
    assert res.completed
    L = _lyapunov_along(res, g)
    q1, q2, q3, V3, V = L[:, 0], L[:, 1], L[:, 2], L[:, 5], L[:, 6]
    aK = g.alpha * g.K
    sat3 = (np.abs(q3[:-1]) > aK) & (np.abs(q3[1:]) > aK)
    assert sat3.sum() > 10, "scenario must start with |q3| > alpha K"
    assert np.all(np.diff(V3)[sat3] < 0)
    unsat = (np.abs(q1) <= g.beta) & (np.abs(q2 + q1) <= aK)
    both = unsat[:-1] & unsat[1:] & (V[:-1] > 1e-16)
    assert both.sum() > 1000
    assert np.all(np.diff(V)[both] < 0)
    # and the decay rate matches V' = -omega q^T M q (lambda_min(M) = 1/2): V' <= -omega V
    Vdot = L[:, 10]
    assert np.all(Vdot[unsat] <= -omega * V[unsat] * (1 - 1e-9))


def test_omega_one_is_the_papers_controller():
    """The generated scaled controller at omega = 1 equals printed (16) with (13)."""
    lib = load_library()
    rng = np.random.default_rng(7)
    n = 2000
    x = np.column_stack([rng.uniform(0.1, 1.2, n), rng.uniform(-2, 2, n), rng.uniform(0.3, 6, n)])
    r = np.column_stack([rng.uniform(0, 0.6, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n),
                         rng.uniform(-3, 3, n)])
    P = PAPER_PLANT.as_array()
    G = NestedGains().as_array()
    u, _ = lib.batch("nested", x, r, P, G)
    hp, _ = lib.batch("h_p", x, P)
    F, _ = lib.batch("flat_map", x, P)
    v_c = u[:, 0] * hp[:, 1] + hp[:, 0] - r[:, 3]
    e = F - r[:, :3]
    q = e @ np.array(paper.eq13_T(), dtype=float).T
    import sympy as sp

    v16 = sp.lambdify([paper.q1, paper.q2, paper.q3, paper.K, paper.alpha, paper.beta],
                      paper.eq16_v(), "numpy")
    v_p = v16(q[:, 0], q[:, 1], q[:, 2], 1.0, 3.0, 1.5)
    scale = np.maximum(1.0, np.abs(hp[:, 0]))
    assert np.max(np.abs(v_c - v_p) / scale) < 1e-10


@pytest.mark.parametrize("mismatch", [False, True])
@pytest.mark.parametrize("reference", ["sine", "bezier"])
@pytest.mark.parametrize("controller", sorted(controllers()))
def test_a_run_stopped_at_t0_has_nan_error_metrics(controller, reference, mismatch):
    """x0 on the gap stops every loop at its first evaluation, with no row: the error
    metrics are undefined (nan), the energy 0.  Each generated loop (controller x reference
    x general/nominal kernel) writes its own metrics; kills ``rows > 0`` -> ``rows >= 0`` in
    any of them (which would report final_error = 0 for a run that logged nothing; found by
    make mutation in maglev_sim_run_sliding_sine)."""
    kw = dict(controller_params=PAPER_PLANT.replace(m=1.1 * PAPER_PLANT.m)) if mismatch else {}
    res = simulate(controller, reference, (0.0, 0.0, 0.5), t_final=0.01, dt=1e-3, **kw)
    assert res.status == "zero_air_gap" and len(res.t) == 0
    assert all(math.isnan(res.metrics[k]) for k in ("final_error", "rms_error", "max_abs_u"))
    assert res.metrics["energy"] == 0.0
