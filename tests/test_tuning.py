"""Omega criteria and the recommendation: each requirement is what it says."""

from __future__ import annotations

import numpy as np
import pytest

from maglev_sym.analysis.tuning import clear_of_singular_set, completes, recommend_omega, tracks
from maglev_sym.runtime.simulation import SimulationResult, simulate

PAPER_X0 = (-0.1, 0.0, 0.5)


def _result(x1, ref_end=0.4, status=0):
    n = len(x1)
    x = np.column_stack([x1, np.zeros(n), np.ones(n)])
    return SimulationResult(np.arange(n) * 1e-3, x, np.zeros(n), np.full(n, ref_end),
                            np.zeros(n), "completed" if status == 0 else "blowup", status,
                            n * 1e-3, {"final_error": 0.0})


def test_clear_of_singular_set_counts_the_gap_crossings():
    one_crossing = np.linspace(-0.1, 0.4, 50)
    assert clear_of_singular_set(_result(one_crossing))
    # down through 0 and back: two more crossings than needed
    there_and_back = np.concatenate([np.linspace(0.2, -0.3, 30), np.linspace(-0.3, 0.4, 30)])
    assert not clear_of_singular_set(_result(there_and_back))
    # a swing past pi/2 (cos x1 < 0), no extra crossing
    assert not clear_of_singular_set(_result(np.concatenate([np.linspace(0.4, 1.7, 30),
                                                             np.linspace(1.7, 0.4, 30)])))
    assert not clear_of_singular_set(_result(one_crossing, status=8))


def test_completes_and_tracks():
    r = _result(np.linspace(0.3, 0.4, 10))
    assert completes(r) and tracks(1e-3)(r)
    r.metrics["final_error"] = 2e-3
    assert completes(r) and not tracks(1e-3)(r)


@pytest.mark.parametrize("bad", [dict(grid=()), dict(grid=(0.0, 1.0)), dict(tol=0.0),
                                 dict(u_max=-1.0), dict(max_fall=-0.1),
                                 dict(sample_periods=(0.0,))])
def test_recommend_omega_refuses_bad_arguments(bad):
    with pytest.raises(ValueError):
        recommend_omega(PAPER_X0, **bad)


@pytest.mark.slow
def test_the_recommended_omega_meets_every_requirement_when_rerun():
    rec = recommend_omega(PAPER_X0, grid=(1.0, 6.0))
    assert [c.ok for c in rec.checks] == [False, True] and rec.omega == 6.0
    for ref, tf in (("bezier", 10.0), ("sine", 16.0)):
        r = simulate("nested", ref, PAPER_X0, t_final=tf, omega=6.0)
        assert r.completed and r.metrics["final_error"] < 1e-3 and r.metrics["max_abs_u"] <= 30
        assert np.min(r.x[:, 0]) >= min(-0.1, np.min(r.x1_ref)) - 0.05
        for Ts in (1e-3, 2e-3, 5e-3):
            z = simulate("nested", ref, PAPER_X0, t_final=tf, omega=6.0, sample_period=Ts,
                         u_max=30.0)
            assert z.completed and z.metrics["final_error"] < 1e-3 and z.metrics["max_abs_u"] <= 30
