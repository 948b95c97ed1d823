"""Premises of the equivalence arguments of ``make mutation`` (tests/mutation/survivors.py).

A surviving mutant counts as equivalent only if the argument's premise is pinned by a
test.  These tests check those premises on the generated simulator through the public
``simulate`` API, with hand-chosen states (no value is taken from the code under test).
"""

from __future__ import annotations

import pytest

from maglev_sym.simulation import simulate


@pytest.mark.parametrize("controller", ["nested", "sliding"])
@pytest.mark.parametrize("reference", ["sine", "bezier"])
@pytest.mark.parametrize("x3", [0.0, 1e-300, -1e-300])
def test_zero_current_stops_before_the_sign_test(controller, reference, x3):
    """A step never starts at x3 = 0: p = 2 alpha1 x3 / (L sin^2 x1) is 0 there (below
    P_MIN > 0), the stage's check stops the run with status 4 before the loop records the
    sign of the current (``i_pos = x3 > 0``), so ``x3 > 0`` and ``x3 >= 0`` never differ
    where they are evaluated.  Also fails if the zero-current check were dropped."""
    res = simulate(controller, reference, (0.4, 0.0, x3), t_final=0.01, dt=1e-3)
    assert res.status == "zero_current"
    assert res.t_stop == 0.0 and len(res.t) == 0


@pytest.mark.parametrize("controller", ["nested", "sliding"])
def test_zero_gap_stops_before_the_sign_test(controller):
    """Likewise for the gap: at sin x1 = 0 the run stops with status 3 before the loop
    records the gap's sign (``g_pos = gap > 0``)."""
    res = simulate(controller, "sine", (0.0, 0.0, 1.0), t_final=0.01, dt=1e-3)
    assert res.status == "zero_air_gap"
    assert res.t_stop == 0.0 and len(res.t) == 0
