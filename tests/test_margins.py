"""The margins of the linearised loops (maglev_sym/analysis/loop.py, analysis/margins.py).

Every check is against a computation that does not share the code under test:

* the Jacobians against central differences of the *generated C* controller functions at
  the equilibrium of ``symbolic/equilibrium.py``, and the plant's against
  ``controllers/lqr.jacobian`` (kills swapped Jacobian columns, a wrong operating point,
  a wrong equilibrium current or controller state);
* the feedback-linearising loops against their closed form 1 + L(s) = (s^3 + k3 s^2 + k2 s
  + k1) / det(sI - A) (kills a sign error in the loop, 1 - L for 1 + L, a loop cut in the
  wrong place);
* the LQR loops at their design point against Kalman's guarantees, abs(1 + L) >= 1, PM >=
  60 deg, GM down <= 1/2, GM up infinite (kills a sign error; and the guarantee fails at
  another point: kills a loop linearised at the design point whatever point is asked);
* the margins against python-control's ``stability_margins`` and, for the delay margin,
  the closed loop with a 12th-order Pade delay stable 3 % below it and unstable 3 % above
  (kills a delay margin from the wrong crossover or a phase-lead rotation);
* the gain margins against the closed-loop eigenvalues along the loop-gain axis;
* the laws with no linearisation: their C derivative grows without bound as the step
  shrinks (kills a switching law reported as linearisable or a smooth one as not);
* the table iterates the plant and controller registries; docs/MARGINS.md and
  docs/CONTROLLERS.md show the lines it renders (kills a stale document).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from maglev_sym.analysis import margins as M
from maglev_sym.analysis.loop import NotLinearisableError, linearise, operating_points
from maglev_sym.analysis.tracking import tail_rms
from maglev_sym.controllers import controllers, lqr
from maglev_sym.plants import get_plant, plants
from maglev_sym.references import get_reference
from maglev_sym.runtime.bindings import load_library
from maglev_sym.symbolic.equilibrium import equilibrium_state

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def entries():
    """Every (plant, controller, operating point) of the registries: ``table()``, once."""
    return M.table()


def _linearisable(entries):
    return [e for e in entries if e.loop is not None]


def _c_jacobian(c, pl, y, h_rel=1e-7):
    """d(z', u)/d(x, z) of the generated C controller function at rest at y, by central
    differences (steps h_rel times the declared range of each state, h_rel for z)."""
    lib = load_library(plant=pl.name)
    x = np.array(equilibrium_state(y, plant=pl), dtype=float)
    m = len(c.states)
    xa = np.concatenate([x, np.zeros(m)])
    ref = np.array([y, 0.0, 0.0, 0.0])
    gains = c.gains_for(pl).as_array()

    def u(v):
        return lib.call(c.name, v, ref, pl.params.defaults, gains, *([[math.inf]] if m else []))

    J = np.zeros((len(u(xa)), len(xa)))
    for i in range(len(xa)):
        h = h_rel * (np.ptp(pl.state_range[i]) if i < len(x) else 1.0)
        e = np.zeros(len(xa))
        e[i] = h
        J[:, i] = (u(xa + e) - u(xa - e)) / (2 * h)
    return J


def test_the_table_iterates_the_registries(entries):
    """Kills a hand list of controllers or plants, or a point missing."""
    got = {(e.plant, e.controller) for e in entries}
    assert got == {(p, c) for p in plants() for c in controllers()}
    for p in plants():
        ys = [e.point.y for e in entries if e.plant == p]
        assert ys == [pt.y for pt in operating_points(p)] * len(controllers())
    c, a, _ = get_plant(None).default_reference(get_reference("sine"))
    assert [pt.y for pt in operating_points()] == pytest.approx([c, c - a, c + a])
    for e in entries:
        assert (e.margins is None) == (e.loop is None or bool(e.reason)), e


def test_jacobians_are_the_generated_c_and_the_plant_jacobian(entries):
    """K_x, K_z, G_x, G_z against central differences of the C law (z' rows then u), A, B
    against lqr.jacobian at the same point, x against equilibrium_state.  Kills swapped
    columns, a wrong point, a wrong equilibrium."""
    for e in _linearisable(entries):
        lp, pl, c = e.loop, get_plant(e.plant), controllers()[e.controller]
        J = _c_jacobian(c, pl, e.point.y)
        K = np.hstack([lp.Kx, lp.Kz])[0]
        assert np.allclose(J[-1], K, rtol=1e-6, atol=1e-7 * np.abs(K).max()), e
        G = np.hstack([lp.Gx, lp.Gz])
        assert np.allclose(J[:-1], G, rtol=1e-6, atol=1e-7 * max([1.0, *np.abs(G).ravel()])), e
        A, B = lqr.jacobian(e.point.y, plant=pl)
        assert np.allclose(lp.A, A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
        assert np.allclose(lp.B, B, rtol=1e-12)
        assert np.allclose(lp.x, equilibrium_state(e.point.y, plant=pl), rtol=1e-12)
        assert not lp.Gu.any()  # no registered z' reads the applied input


def test_laws_without_a_linearisation_have_an_unbounded_c_derivative(entries):
    """sign(sigma) (derivative ~ 1/h) and |sigma|^(1/2) (~ 1/sqrt(h)) at sigma = 0: the C
    law's difference quotient grows as the step shrinks; for every linearised law it does
    not.  Kills a switching law linearised (its sign dropped) or a smooth one refused."""
    for e in entries:
        c, pl = controllers()[e.controller], get_plant(e.plant)
        coarse, fine = (np.abs(_c_jacobian(c, pl, e.point.y, h)[-1]).max() for h in (1e-6, 1e-8))
        if e.loop is None:
            assert e.reason.startswith("not linearisable") and fine > 3 * coarse, e
            with pytest.raises(NotLinearisableError):
                linearise(c, pl, e.point)
        else:
            assert fine == pytest.approx(coarse, rel=1e-3), e


@pytest.mark.parametrize("plant", list(plants()))
def test_feedback_linearising_loop_has_its_closed_form(plant):
    """u = (y''' - k.e - h) / p cancels the plant: 1 + L(s) = (s^3 + k3 s^2 + k2 s + k1) /
    det(sI - A), A = lqr.jacobian at the point.  Kills 1 - L, a loop cut after the
    controller, and a wrong operating point (the extremes' det(sI - A) differ)."""
    pl = get_plant(plant)
    k1, k2, k3 = controllers()["linearizing"].gains_for(pl).as_array()
    w = np.logspace(-2, 3, 41)
    s = 1j * w
    for pt in operating_points(pl):
        A, _ = lqr.jacobian(pt.y, plant=pl)
        expected = (s**3 + k3 * s**2 + k2 * s + k1) / np.array([np.linalg.det(si * np.eye(3) - A)
                                                                for si in s])
        lp = linearise("linearizing", pl, pt)
        assert np.allclose(1.0 + lp.L(w), expected, rtol=1e-9), pt
        assert np.allclose(lp.S(w), 1.0 / expected, rtol=1e-9), pt
        # S(0) = det(-A) / omega^3, the report's statement
        assert abs(lp.S([0.0])[0]) == pytest.approx(abs(np.linalg.det(-A)) / k1, rel=1e-9)


@pytest.mark.parametrize("plant", list(plants()))
@pytest.mark.parametrize("name", ["lqr", "lqi"])
def test_lqr_loops_have_kalmans_margins_at_their_design_point(plant, name):
    """An LQR state feedback cut at the input: abs(1 + L) >= 1 everywhere, so Ms = 1,
    PM >= 60 deg, GM down <= 1/2, GM up infinite; lqi is the LQR of the augmented state.
    At another point the guarantee is lost on the beam.  Kills a sign error in L, the
    wrong gains, a loop linearised at the design point whatever the point asked."""
    assert name in controllers()
    pl = get_plant(plant)
    centre = operating_points(pl)[0]
    assert centre.y == pytest.approx(lqr.operating_point(pl))  # the design point
    lp = linearise(name, pl, centre)
    m = M.margins(lp)
    w = M.frequency_grid(lp)
    assert np.min(np.abs(1.0 + lp.L(w))) >= 1.0 - 1e-9
    assert m.ms <= 1.0 + 1e-9 and m.phase >= 60.0 - 1e-6
    assert m.gain_down <= 0.5 + 1e-6 and math.isinf(m.gain_up)
    K = controllers()[name].gains_for(pl).as_array()
    assert np.allclose(np.hstack([lp.Kx, lp.Kz])[0], -K, rtol=1e-12)
    if plant == "beam_balance" and name == "lqr":
        assert M.margins(linearise(name, pl, operating_points(pl)[1])).ms > 1.01


def test_margins_agree_with_python_control_and_a_pade_delay(entries):
    """PM, the crossover and the gain margins against ``control.stability_margins``; the
    delay margin: the loop with a 12th-order Pade delay is stable at 0.97 DM, unstable at
    1.03 DM.  Kills a wrong crossover, a lead rotation taken as a delay, a gain margin
    from a crossing that does not destabilise."""
    control = pytest.importorskip("control")
    for e in _linearisable(entries):
        lp, m = e.loop, e.margins
        AL, BL, CL = lp.open_loop
        sys = control.ss(AL, BL, CL, 0)
        gm, pm, _, _, wgc, _ = control.stability_margins(sys, returnall=True)
        assert m.phase == pytest.approx(min(abs(np.asarray(pm))), rel=1e-4, abs=1e-4), e
        assert any(abs(m.crossover - x) < 1e-4 * x for x in np.atleast_1d(wgc)), e
        for k in (m.gain_down, m.gain_up):
            if 0.0 < k < math.inf:
                assert any(abs(k - g) < 1e-4 * g for g in np.atleast_1d(gm)), (e, k, gm)

        assert _max_real(control, sys, 0.97 * m.delay) < 0 < _max_real(control, sys,
                                                                       1.03 * m.delay), e


def _max_real(control, sys, tau):
    """The largest real part of the closed loop of ``sys`` with a Pade delay ``tau``."""
    D = control.tf2ss(control.tf(*control.pade(tau, 12)))
    return np.max(np.linalg.eigvals(control.feedback(sys * D, 1).A).real)


def test_gain_margins_are_where_the_eigenvalues_cross(entries):
    """Stable for every loop gain strictly between the margins (a log scan), unstable just
    outside a finite one.  Kills an interval taken on the wrong side of a crossing."""
    def stable(lp, k):
        return np.all(np.linalg.eigvals(lp.closed_loop(k)).real < 0)

    for e in _linearisable(entries):
        lp, m = e.loop, e.margins
        lo = m.gain_down if m.gain_down > 0 else 1e-3
        hi = m.gain_up if math.isfinite(m.gain_up) else 1e3
        ks = np.exp(np.linspace(math.log(lo), math.log(hi), 202)[1:-1])
        assert all(stable(lp, k) for k in ks), e
        if math.isfinite(m.gain_up):
            assert not stable(lp, m.gain_up * 1.001), e
        if m.gain_down > 0:
            assert not stable(lp, m.gain_down * 0.999), e


def test_noise_to_input_is_S_times_the_controllers_x1_path(entries):
    """u / n = S(s) C1(s), C1 = du/dx1 + K_z (sI - G_z)^-1 G_x e1 (the controller's path from
    x1); its limit at high frequency du/dx1; peaks no smaller than the grid's values.
    Kills the noise injected at the wrong state or without the controller's dynamics."""
    w = np.logspace(-2, 4, 61)
    for e in _linearisable(entries):
        lp, m = e.loop, e.margins
        C1 = lp.Kx[0, 0] + np.array([(lp.Kz @ np.linalg.solve(1j * wi * np.eye(lp.Gz.shape[0])
                                                               - lp.Gz, lp.Gx[:, :1]))[0, 0]
                                     if lp.Gz.size else 0.0 for wi in w])
        assert np.allclose(lp.noise_to_input(w), lp.S(w) * C1, rtol=1e-8), e
        assert m.noise_hf == pytest.approx(abs(lp.Kx[0, 0]), rel=1e-12)
        assert m.noise_peak >= np.abs(lp.noise_to_input(w)).max() * (1 - 1e-9)
        assert m.ms >= np.abs(lp.S(w)).max() * (1 - 1e-9)


def test_bad_input_is_a_value_error():
    """Kills an equilibrium that does not exist accepted, an unknown name passed through."""
    with pytest.raises(ValueError, match="controller must be one of"):
        linearise("no_such", None, 0.4)
    with pytest.raises(ValueError):
        linearise("nested", None, 2.0)  # cos x1 < 0: no current holds the beam


def test_delay_runs_apply_the_delay():
    """The runs are the firmware loop of DELAY_SETTING with SensorModel(delay=k): kills a
    delay that is not passed (both runs equal) or a setting other than the stated one."""
    import maglev_sym as ms

    name = next(iter(controllers()))
    got = M.delay_runs(name)
    for d in M.DELAYS:
        res = ms.simulate(name, "sine", t_final=16.0, sample_period=5e-3, u_max=30.0,
                          backend="firmware", sensor=ms.SensorModel(delay=d))
        assert got[d]["tail_rms"] == tail_rms(res, "sine")
    assert got[0]["tail_rms"] != got[1]["tail_rms"]


def test_the_documents_show_these_numbers(entries):
    """docs/MARGINS.md (``maglev-sym margins``) and the registry rows of docs/CONTROLLERS.md
    (``maglev-sym compare``) contain the lines the table renders now.  Kills a stale
    document after a change of a law, a gain or the analysis."""
    from maglev_sym.reports.margins import loop_table

    margins_md = (ROOT / "docs" / "MARGINS.md").read_text(encoding="utf-8")
    compare_md = (ROOT / "docs" / "CONTROLLERS.md").read_text(encoding="utf-8")
    for p in plants():
        by = {}
        for e in entries:
            if e.plant == p:
                by.setdefault(e.controller, []).append(e)
        lines = loop_table(by)[2:-1]
        assert len(lines) == 3 * len(controllers())
        for line in lines:
            assert line in margins_md, line
            if p == "beam_balance":
                assert line in compare_md, line
