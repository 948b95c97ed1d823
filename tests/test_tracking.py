"""The one tracking definition applied to a simulation result (analysis/tracking.py).

Each case builds a result by hand, so the expected RMS is computed here from the
definition (window = the last period of the sine, t in [8, 16] s), not by the code
under test.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from maglev_sym.analysis.tracking import HORIZON, tail_rms, tail_start, tracks_result


def _result(err, completed=True, t_end=None):
    t_end = HORIZON["sine"] if t_end is None else t_end
    t = np.arange(0.0, t_end + 5e-4, 1e-3)
    ref = 0.4 + 0.1 * np.sin(np.pi * t / 4)
    x = np.zeros((t.size, 3))
    x[:, 0] = ref + err(t)
    return SimpleNamespace(t=t, x=x, x1_ref=ref, completed=completed)


def test_only_the_window_counts():
    """A large error before 8 s and 2e-4 rad after: tracks (kills a window that starts
    earlier, e.g. the whole run or the old 4 s tail measured from the wrong end)."""
    res = _result(lambda t: np.where(t < tail_start("sine") - 1e-9, 1.0, 2e-4))
    assert tail_rms(res, "sine") == pytest.approx(2e-4, rel=1e-12)
    assert tracks_result("sine")(res)


def test_error_in_the_first_half_of_the_window_counts():
    """1e-2 rad on [8, 12) s and 0 after: RMS = 1e-2 sqrt(4000/8001), does not track
    (kills a window that is the last 4 s only)."""
    res = _result(lambda t: np.where((t >= 8.0 - 1e-9) & (t < 12.0 - 1e-9), 1e-2, 0.0))
    assert tail_rms(res, "sine") == pytest.approx(1e-2 * math.sqrt(4000 / 8001), rel=1e-12)
    assert not tracks_result("sine")(res)


@pytest.mark.parametrize("kw", [dict(completed=False), dict(t_end=12.0)])
def test_a_run_that_stopped_does_not_track(kw):
    """Zero error but stopped (or short of the horizon): nan, not tracking (kills a
    criterion that looks at the error only)."""
    res = _result(lambda t: 0.0 * t, **kw)
    assert math.isnan(tail_rms(res, "sine"))
    assert not tracks_result("sine")(res)


def test_unknown_reference_is_refused_at_once():
    with pytest.raises(ValueError, match="reference"):
        tracks_result("step")


def test_a_sweep_table_tracks_where_it_completed_below_the_tolerance():
    """Kills a table criterion that ignores the status, or compares with <=."""
    from maglev_sym.analysis.tracking import tracks_table

    table = {"status": np.array([0, 0, 3, 0]),
             "tail_rms_error": np.array([5e-4, 1e-3, 1e-5, np.nan])}
    assert tracks_table(table, 1e-3).tolist() == [True, False, False, False]


def test_the_papers_reading_is_the_final_error_of_a_completed_run():
    """Kills a criterion that accepts a stopped run, a missing one (None), or uses <=."""
    from maglev_sym.analysis.tracking import tracks_at_end

    def res(final, completed=True):
        return SimpleNamespace(completed=completed, metrics={"final_error": final})

    assert tracks_at_end(res(5e-4), 1e-3) and not tracks_at_end(res(1e-3), 1e-3)
    assert not tracks_at_end(res(1e-6, completed=False), 1e-3)
    assert not tracks_at_end(None, 1e-3)
