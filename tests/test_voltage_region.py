"""The guaranteed no-clip region of the nested controller (analysis/voltage_region.py).

* The linear-region closed loop q' = -omega A q is derived here independently (the
  unsaturated (16) written out, the coordinates (13) scaled) and compared with the
  module's, which it derives from the controller's law; A + A^T is positive definite
  (kills a wrong T, a wrong scaling, a sign error in the saturation removal).
* The bound (B) is an upper bound of |u| at random points (kills a bound without the
  saturation level or without |q3|).
* The radius grows with u_max and the exact value is at least the bound's (kills a
  radius that ignores the voltage or the ordering of the two tests).
* Runs started inside the region never exceed u_max unclipped, and runs started far
  outside do (the check can fail: kills a vacuous peak |u|).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from maglev_sym.analysis import voltage_region as V


def test_unsaturate_removes_nested_saturations():
    from maglev_sym.controllers.base import sat

    x, y = sp.symbols("x y", real=True)
    a, b = sp.symbols("a b", positive=True)
    assert V.unsaturate(sat(x + sat(y, b), a)) == x + y


def test_linear_closed_loop_matches_an_independent_derivation():
    w = sp.Symbol("omega", positive=True)
    e1, e2, e3 = sp.symbols("e1:4", real=True)
    e = sp.Matrix([e1, e2, e3])
    q = sp.Matrix([[1, 2, 1], [0, 1, 1], [0, 0, 1]]) * sp.diag(1, 1 / w, 1 / w**2) * e
    v = -w**3 * (q[0] + q[1] + q[2])  # (16), both saturations inactive, time-scaled
    qdot = sp.Matrix([[1, 2, 1], [0, 1, 1], [0, 0, 1]]) * sp.diag(1, 1 / w, 1 / w**2) * \
        sp.Matrix([e2, e3, v])
    A_here = -(qdot.jacobian(e) * q.jacobian(e).inv()) / w
    A = V.linear_closed_loop()
    # the module's omega symbol is the nested gain's; compare numerically at two omegas
    for val in (1.0, 5.5):
        got = np.array(A.subs({s: val for s in A.free_symbols}).tolist(), float)
        want = np.array(sp.simplify(A_here.subs(w, val)).tolist(), float)
        assert np.allclose(got, want)
        assert np.all(np.linalg.eigvalsh(got + got.T) > 0)


def test_the_bound_bounds_the_law():
    from maglev_sym.plants import default_plant

    lam = V.symbols_of_region()
    pl = default_plant()
    P = np.asarray(pl.params.defaults, float)
    rng = np.random.default_rng(3)
    n = 2000
    F = np.column_stack([rng.uniform(0.2, 0.6, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n)])
    r = V.reference_at(rng.uniform(0, 8, n))
    for omega in (1.0, 5.5):
        G = (1.0, 3.0, 1.5, omega)
        args = (tuple(F.T), tuple(r.T), tuple(P), G)
        W = np.asarray(lam["W"](*args), float)
        keep = W > 0
        u = np.abs(np.asarray(lam["u"](*args), float))[keep]
        b = np.asarray(lam["bound"](*args), float)[keep]
        assert keep.sum() > 500
        assert np.all(b >= u - 1e-9 * (1 + u))
        assert np.max(b - u) > 1.0  # it is a bound, not the law again


def test_radius_grows_with_the_limit_and_the_exact_test_is_sharper():
    kw = dict(n_dirs=40, n_times=8, n_radii=60, refine=10)
    b30, b40 = (V.guaranteed_radius(u, 1.0, "bound", **kw) for u in (30.0, 40.0))
    e30 = V.guaranteed_radius(30.0, 1.0, "exact", **kw)
    assert 0 < b30.rho < b40.rho < b40.rho_linear
    assert e30.rho >= b30.rho
    assert b30.u_ref_peak < 30.0 < b30.u_ref_peak + 1.0  # the sine needs ~29.4 V
    with pytest.raises(ValueError, match="u_max"):
        V.guaranteed_radius(0.0)
    with pytest.raises(ValueError, match="which"):
        V.guaranteed_radius(30.0, which="nope")


def test_runs_inside_never_clip_and_far_outside_do():
    rho = V.guaranteed_radius(40.0, 1.0, "exact", n_dirs=40, n_times=8, n_radii=60,
                              refine=10).rho
    inside = V.check_region(rho, 40.0, 1.0, 0.98, n=4, workers=2)
    assert inside.n == 4 and inside.completed == 4 and inside.clipped == 0
    assert inside.v_ratio <= 1.0 + 1e-9  # V never grew along the runs
    far = V.check_region(rho, 40.0, 1.0, 8.0, n=6, workers=2)
    assert far.clipped >= 1


def test_region_map_at_the_equilibrium():
    from maglev_sym.symbolic.equilibrium import equilibrium_current

    r = V.reference_at(np.array([0.0]))[0]
    sl, sh = V.region_map(np.array([0.4]), np.array([equilibrium_current(0.4)]), 1.0)
    # x2 = 0 leaves only e2 = -r1: q = (2 e2, e2, 0), |q| = sqrt(5) |r1|
    assert sl[0, 0] == pytest.approx(np.sqrt(5) * abs(r[1]), rel=1e-9)
    assert sh[0, 0] == pytest.approx(0.0, abs=1e-9)


def test_the_region_stays_on_the_reference_side_of_the_zero_air_gap():
    """At 60 V (omega = 1) the ball is limited by the admissible set; every start on its
    boundary has sin x1 > 0 (kills a test of |sin x1| > 0 only, which let the ball reach
    across x1 = 0: a run from x1(0) = -0.15 then crossed the gap, measured)."""
    r = V.guaranteed_radius(60.0, 1.0, "exact", n_dirs=60, n_times=8, n_radii=60, refine=10)
    x0 = V.initial_states(0.98 * r.rho, 1.0, 64)
    x0 = x0[np.all(np.isfinite(x0), axis=1)]
    assert len(x0) > 32 and np.all(np.sin(x0[:, 0]) > 0)
