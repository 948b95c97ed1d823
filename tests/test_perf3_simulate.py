"""``simulate()``'s reused log views never hand a later run's data to a kept result (issue 12).

A pooled run keeps the views of its last logs (:meth:`SimulatorRun.pooled_logs`) and gives
the same view objects to the next call with as many rows, once no one holds them
(:meth:`SimulatorRun.is_free`).  A caller holding one view only (``r.x``), a view of a view
(``r.t[:3]``) or the whole result must keep its data while other runs of the same size go on.
"""

from __future__ import annotations

import numpy as np
import pytest

from maglev_sym.runtime.simulation import simulate

FIELDS = ("t", "x", "u", "x1_ref", "energy")


def _run(x3):
    return simulate("nested", "sine", (0.4, 0.0, x3), t_final=0.01)


@pytest.mark.parametrize("field", FIELDS)
def test_a_held_view_keeps_its_data(field):
    """Kills: ``is_free`` checking the block's reference count only (a held view of the
    kept tuple does not refer to the block from outside), or skipping one of the five views."""
    kept = getattr(_run(5.0), field)
    want = kept.copy()
    for k in range(5):
        other = _run(6.0 + 0.2 * k)
        # the logged x3 is k sin x1 with k = x3(0) / sin x1(0): x3(0) to 1 ulp
        assert other.x[0, 2] == pytest.approx(6.0 + 0.2 * k, rel=1e-15)
        del other
    np.testing.assert_array_equal(kept, want)


def test_a_view_of_a_view_and_a_whole_result_keep_their_data():
    """Kills: ``is_free`` ignoring the block's reference count once views are kept (a view
    of a view, ``r.x[1:4, 0]``, refers to the block, not to the kept view)."""
    r = _run(5.0)
    part = r.x[1:4, 0]
    want_part, want = part.copy(), {f: getattr(r, f).copy() for f in FIELDS}
    del r
    for k in range(3):
        _run(6.0 + k)
    np.testing.assert_array_equal(part, want_part)
    whole = _run(5.0)
    for k in range(3):
        _run(7.0 + k)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(whole, f), want[f], err_msg=f)


def test_dropped_results_are_reused_and_the_views_show_the_new_run():
    """The reuse happens (the fast path is exercised) and a reused view shows the new
    run: kills ``pooled_logs`` returning stale views of another row count."""
    r = _run(5.0)
    address, x = r.t.ctypes.data, r.x
    del r, x
    r2 = _run(6.0)
    assert r2.t.ctypes.data == address
    assert r2.x[0, 2] == 6.0
    del r2
    short = simulate("nested", "sine", (0.4, 0.0, 6.0), t_final=0.005)
    assert len(short.t) == 6 and short.x.shape == (6, 3)
