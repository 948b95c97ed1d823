"""The crossing of x1 = 0 does not depend on dt (issue 13, item 6).

The continuous-time loop integrates k = x3 / sin x1 for the current with the stage in
its regular form (maglev_sym/codegen/simulator/stages.py: G cancelled in SymPy), so a removable
crossing (L_c = L) is a regular point: the same run at dt = 1, 0.5, 0.25 and 0.125 ms
has the same stop reason and its trajectories converge.  A singular crossing (L_c != L)
still stops with zero_air_gap, a true p = 0 crossing with zero_current.  No time is
measured; every expected value is an outcome of the exact solution's structure, not an
output pasted from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from maglev_sym import PlantParams
from maglev_sym.codegen.functions import function_specs
from maglev_sym.codegen.simulator.kernels import stage_models
from maglev_sym.codegen.simulator.stages import divides_by, regular_stage
from maglev_sym.plants import get_plant
from maglev_sym.runtime.simulation import simulate

DTS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
X_EQ = (-0.1, 0.0, 1.456312484226353)  # the equilibrium at x1 = -0.1 (docs/ERRATA.md)
BEAM = get_plant("beam_balance")
PAPER_X0 = BEAM.initial_state  # the paper's printed start (no longer simulate's default)


def _runs(controller, reference, t_final, **kw):
    return {dt: simulate(controller, reference, t_final=t_final, dt=dt, **kw) for dt in DTS}


def _diffs(runs):
    """Max |x(h) - x(h/2)| per component on the common grid, for h = 1, 0.5, 0.25 ms."""
    out = []
    for a, b in zip(DTS, DTS[1:]):
        A, B = runs[a].x, runs[b].x[::round(a / b)]
        m = min(len(A), len(B))
        out.append(np.max(np.abs(A[:m] - B[:m]), axis=0))
    return np.array(out)


def test_sliding_sine_through_the_crossing_completes_at_every_dt():
    """The paper's x0, sliding mode, sine: x1 crosses 0 at ~0.78 s.  Mutant killed: the
    x3-form loop (before this change: zero_air_gap at 0.78 s at dt <= 0.5 ms, completed
    at 1 ms), and a regular stage that still divides by sin x1 (a stage landing in
    |sin x1| < 1e-6 would stop)."""
    runs = _runs("sliding", "sine", 4.0, x0=PAPER_X0)
    assert [r.status for r in runs.values()] == ["completed"] * 4
    x1 = runs[DTS[-1]].x[:, 0]
    assert x1.min() < 0.0 < x1.max()  # it crossed


def test_sliding_with_ten_times_ce_completes_at_every_dt():
    """Ce x 10, rest-to-rest: the exact solution passes the crossing.  Mutant killed: the
    x3-form zero-current monitor (x3 and sin x1 change sign at different steps: flagged
    zero_current at 2.561 s at dt = 1 ms).  The differences shrink with dt (first order:
    the sliding law's switching term, not the crossing)."""
    runs = _runs("sliding", "bezier", 10.0, x0=PAPER_X0, params=PlantParams(Ce=9.9081e-05))
    assert [r.status for r in runs.values()] == ["completed"] * 4
    d = _diffs(runs)[:, 0]
    assert d[1] < 0.75 * d[0] and d[2] < 0.75 * d[1]


def test_nested_through_the_crossing_converges():
    """Bezier from the equilibrium at -0.1 rad: x1 crosses 0; every dt completes and the
    final states agree to far below the x3 form's spread (~2e-5 rad between dt's): the
    nested loop is linear in the flat coordinates, RK4's error is at rounding level.
    Mutant killed: the x3-form loop (the 0/0 at the crossing evaluated in floating point)."""
    runs = _runs("nested", "bezier", 4.0, x0=X_EQ)
    assert [r.status for r in runs.values()] == ["completed"] * 4
    x1 = runs[DTS[-1]].x[:, 0]
    assert x1[0] < 0.0 < x1.max()
    assert np.all(_diffs(runs) < 1e-9)
    finals = np.array([r.x[-1, 0] for r in runs.values()])
    assert np.ptp(finals) < 1e-9


def test_nested_sine_true_zero_current_is_kept():
    """The paper's x0, nested, sine: p = 0 (k = 0 with sin x1 != 0) near 1.13 s at every
    dt.  Mutant killed: a zero-current monitor that no longer looks at k's sign."""
    for dt, r in _runs("nested", "sine", 4.0, x0=PAPER_X0).items():
        assert r.status == "zero_current", dt
        assert 1.12 < r.t_stop < 1.14
        assert abs(np.sin(r.x[-1, 0])) > 0.5  # far from the gap: not the crossing


def test_mismatched_inductance_is_a_singular_crossing():
    """L_c = L / 1.05: k' has the term (L_c / L - 1) k x2 cot x1, the crossing is singular
    and the run stops with zero_air_gap as it reaches x1 = 0, at every dt.  Mutant
    killed: the gap_l flag ignored (the regularised 1 / G integrated through)."""
    ctrl = PlantParams().replace(L=PlantParams().L / 1.05)
    for dt, r in _runs("nested", "bezier", 4.0, x0=X_EQ, controller_params=ctrl).items():
        assert r.status == "zero_air_gap", dt
        assert abs(r.x[-1, 0]) < 0.05  # stopped at the crossing, x1 ~ 0


def test_other_mismatch_leaves_the_crossing_removable():
    """m 10 % off with L exact: the crossing stays removable (general kernel, gap_l = 0).
    Mutant killed: the general kernel's flag set for any mismatch (not L_c != L only)."""
    ctrl = PlantParams().replace(m=1.1 * PlantParams().m)
    runs = _runs("nested", "bezier", 4.0, x0=X_EQ, controller_params=ctrl)
    assert [r.status for r in runs.values()] == ["completed"] * 4
    assert runs[DTS[-1]].x[:, 0].max() > 0.0


def test_the_python_twin_crosses_like_the_c():
    """The twin integrates k too: the same run through the crossing, C vs Python (the
    twin evaluates the SymPy stage, the C its split, CSE'd, printed kernel).  Mutant
    killed: a printing or splitting error of the regular stage, a twin in x3."""
    c = simulate("nested", "bezier", x0=X_EQ, t_final=3.0, dt=1e-3)
    py = simulate("nested", "bezier", x0=X_EQ, t_final=3.0, dt=1e-3, backend="python")
    assert c.status == py.status == "completed"
    assert c.x[:, 0].max() > 0.0
    np.testing.assert_allclose(py.x, c.x, rtol=0, atol=1e-9)


@pytest.mark.parametrize("x3", [0.5, -0.5, 6.4])
def test_the_logged_current_is_x3(x3):
    """The logs hold x3 = k sin x1, not k: the first row is x0 itself, to the bit (k sin x1
    gives 6.4 as 6.3999999999999995), the next ones k G (k = x3 / sin 0.4 would be 2.57
    x3).  Mutant killed: logging the integrated k, row 0 logged as k G."""
    r = simulate("nested", "sine", x0=(0.4, 0.0, x3), t_final=0.01, dt=1e-3)
    assert r.x[0, 2] == x3  # exactly: row 0 is x0 (k sin x1 would give 6.3999999999999995)
    assert abs(r.x[1, 2] / x3 - 1.0) < 0.5
    p = simulate("nested", "sine", x0=(0.4, 0.0, x3), t_final=0.01, dt=1e-3, backend="python")
    assert p.x[0, 2] == x3
    np.testing.assert_allclose(p.x, r.x, rtol=0, atol=1e-12)


def test_x0_on_the_gap_stops_on_the_gap():
    """x0 with sin x1 = 0: k cannot be formed, zero_air_gap at t = 0, no row.  Mutant
    killed: k formed as x3 / 0 (inf), or the start not checked."""
    r = simulate("nested", "sine", x0=(0.0, 0.0, 0.5), t_final=0.1, dt=1e-3)
    assert r.status == "zero_air_gap" and r.t_stop == 0.0


def test_regular_stage_equals_the_x_form_off_the_gap():
    """The regular stage's outputs at random states off the gap equal the x-form fused
    stage's (k' = (x3' - k cos x1 x2) / sin x1 at x3 = k sin x1), for every controller
    and every model (general; nominal: every ``_c`` the plant's; exact_l: L_c = L, the
    others drawn apart); and no output of the nominal and exact_l linearizing stages
    divides by sin x1.  Mutant killed: a wrong cancellation or split of the drift, a lost
    term, an exact_l stage that equates more parameters than L (its m_c would be m)."""
    rng = np.random.default_rng(7)
    specs = {s.name: s for s in function_specs(BEAM)}
    x1, x2, x3 = BEAM.state_symbols
    for name in ("nested", "sliding", "linearizing", "lqr", "sliding_bl"):
        xf = specs[f"stage_{name}"]
        for model in stage_models(BEAM, name):
            rg = regular_stage(BEAM, name, model)
            syms = [s for k in xf.arg_kinds() for s in k.symbols]
            f_x = sp.lambdify(syms, [e for _, e in xf.outputs], modules="math")
            f_k = sp.lambdify(syms, [e for _, e in rg.outputs], modules="math")
            for _ in range(5):
                vals = {s: float(v) for s, v in zip(syms, rng.uniform(0.3, 1.2, len(syms)))}
                vals[sp.Symbol("u_max", real=True)] = float("inf")
                for s in syms:  # the controller's model: the plant's where the model says
                    if s.name.endswith("_c") and (model == "nominal" or (
                            model == "exact_l" and s.name == "L_c")):
                        vals[s] = vals[sp.Symbol(s.name[:-2], positive=True)]
                k = vals[x3]
                ox = f_x(*[vals[s] if s != x3 else k * np.sin(vals[x1]) for s in syms])
                ok = f_k(*[vals[s] for s in syms])
                kdot = (ox[2] - k * np.cos(vals[x1]) * vals[x2]) / np.sin(vals[x1])
                np.testing.assert_allclose([ok[0], ok[1], ok[2], ok[-1]],
                                           [ox[0], ox[1], kdot, ox[-1]], rtol=1e-9)
            if model != "general" and name != "lqr":
                assert not any(divides_by(e, sp.sin(x1)) for _, e in rg.outputs)


def test_select_model_picks_the_variant_and_refuses_short_vectors():
    """The twin's model choice (the C's, once per run): nominal when every value is equal,
    exact_l when only L is, general otherwise and for the LQR (no exact_l stage); a vector
    of the wrong length is a ValueError, not a silent zip.  Mutant killed: exact_l chosen
    with L mismatched, or for a controller without that stage."""
    from maglev_sym.codegen.simulator.stages import select_model
    from maglev_sym.runtime.parameters import PAPER_PLANT as P

    plant = [float(v) for v in P.as_array()]
    names = [s.name for s in BEAM.params.symbols]
    m_off = list(plant)
    m_off[names.index("m")] *= 1.1
    l_off = list(m_off)
    l_off[names.index("L")] *= 1.0 + 1e-12
    assert select_model(BEAM, "nested", plant, plant) == "nominal"
    assert select_model(BEAM, "nested", plant, m_off) == "exact_l"
    assert select_model(BEAM, "nested", plant, l_off) == "general"
    assert select_model(BEAM, "lqr", plant, m_off) == "general"
    with pytest.raises(ValueError, match="values each"):
        select_model(BEAM, "nested", plant, m_off[:-1])
