"""The controller comparison (maglev_sym/analysis/compare.py, reports/compare.py).

* The rows come from the registry (a controller added to the registry appears; kills a
  hand-typed list) plus the scaled nested and super-twisting rows at the given omega.
* The largest working Ts is the end of the *contiguous* range (kills "any Ts that
  works", off-by-one, and "continuous only" reported as a period).
* The summary counts failures and target hits over the whole +-5 % set (kills a worst
  over the one-at-a-time runs only, or failed runs counted as meeting the target).
* The thread pool does not change a result (kills shared state between runs).
* The region-of-attraction map has the grid's orientation (kills a transposed reshape).
* The rest error of a model error: its first-order coefficient is the F3 bias
  3 alpha2 cos y / omega^2, computed here from the plant's numbers (kills a wrong sign,
  a wrong power of omega, the error applied to the plant instead of the model).
* The random model errors are seeded, within +-5 % and applied to the right parameters of
  the controller's model; a swing over the top is a crossing of the gap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from maglev_sym.analysis import compare as C


def test_rows_follow_the_registry(monkeypatch):
    import maglev_sym.controllers as ctrl

    reg = dict(ctrl.controllers())
    assert [r.label for r in C.rows(omega=3.0) if not r.gain_overrides] == list(reg)
    scaled = [r for r in C.rows(omega=3.0) if r.gain_overrides]
    assert [r.controller for r in scaled] == ["nested", "super_twisting"]
    assert scaled[0].omega == 3.0 and scaled[0].gain_overrides == {"omega": 3.0}
    # the super-twisting row: the gain rule at the same bandwidth (surface (s + 3)^2)
    from maglev_sym.controllers.super_twisting import gains_for_bandwidth

    st = scaled[1].gain_overrides
    assert tuple(st.values()) == gains_for_bandwidth(3.0) and st["lambda1"] == 9.0
    extra = dict(reg, extra_ctrl=reg["sliding"])
    monkeypatch.setattr(C, "controllers", lambda: extra)  # the registry as compare sees it
    assert "extra_ctrl" in [r.label for r in C.rows(omega=3.0)]


def _fake(tails):
    """run_row replacement: the tail RMS of each Ts from ``tails`` (None: a failure)."""
    def run(row, keep=True, sample_period=None, **kw):
        v = tails[sample_period]
        return {"status": "completed" if v is not None else "zero_current", "t_stop": 1.0,
                "tail_rms": v, "peak_u": 1.0, "energy": 1.0}
    return run


@pytest.mark.parametrize("good, expected", [
    (3, 3e-3),  # 1, 2, 3 ms work, 4 ms fails (later ones work again: not counted)
    (0, 0.0),  # only continuous time
    (len(C.TS_GRID), C.TS_GRID[-1]),  # the whole grid
])
def test_largest_ts_is_the_end_of_the_contiguous_range(monkeypatch, good, expected):
    grid = (None,) + C.TS_GRID
    tails = {ts: (1e-4 if k <= good or k >= good + 2 else 5e-3) for k, ts in enumerate(grid)}
    monkeypatch.setattr(C, "run_row", _fake(tails))
    got = C.largest_ts(C.Row("x", "nested"))["largest"]
    assert got == pytest.approx(expected) if expected else got == expected


def test_largest_ts_is_none_when_continuous_time_misses(monkeypatch):
    tails = {ts: 1e-4 for ts in C.TS_GRID}
    tails[None] = None
    monkeypatch.setattr(C, "run_row", _fake(tails))
    assert C.largest_ts(C.Row("x", "nested"))["largest"] is None


def test_summary_counts_the_whole_set():
    from maglev_sym.analysis.compare import summary

    ok = {"status": "completed", "t_stop": 16.0, "tail_rms": 5e-4, "peak_u": 29.0,
          "energy": 9e3}
    bad = {"status": "zero_current", "t_stop": 2.0, "tail_rms": None, "peak_u": None,
           "energy": None}
    big = dict(ok, tail_rms=0.2)
    robust = {(n, r, ts): ok for ts in C.SAMPLE_PERIODS for n, r in C.PERTURBATIONS}
    robust.update({("none", 0.0, ts): big for ts in C.SAMPLE_PERIODS})  # not in the set
    robust[("m", 0.05, None)] = bad
    rand = {ts: [ok, big] for ts in C.SAMPLE_PERIODS}
    c = C.Comparison((C.Row("x", "nested"),), {"x": ok}, {"x": robust}, {"x": rand},
                     np.zeros((2, 4)), {"x": {"largest": 2e-3}},
                     {"x": {"area": 1.5}}, (3, 2), {}, 1)
    s = summary(c)["x"]
    n_set = len(C.PERTURBATIONS) * len(C.SAMPLE_PERIODS) + 2 * len(C.SAMPLE_PERIODS)
    assert s["n_set"] == n_set and s["n_failed"] == 1
    assert s["worst"] == 0.2 and s["meets"] == n_set - 1 - len(C.SAMPLE_PERIODS)
    assert s["roa"] == 1.5 and s["ts"] == 2e-3


def test_threads_do_not_change_a_result(monkeypatch):
    monkeypatch.setattr(C, "SAMPLE_PERIODS", (2e-3,))
    monkeypatch.setattr(C, "PERTURBATIONS", [("m", 0.05), ("R", -0.05), ("L", 0.05)])
    row = C.Row("nested", "nested")
    one, two = C.robustness(row, workers=1), C.robustness(row, workers=2)
    assert one == two and len(one) == 4
    assert len({v["tail_rms"] for v in one.values()}) == 4  # the errors do differ


def test_roa_map_has_the_grid_orientation():
    row = C.Row("nested", "nested")
    got = C.roa_area((row,), grid=(3, 2), workers=1)["nested"]
    assert got["ok"].shape == (3, 2)
    for i, a in enumerate(got["x1"]):
        for j, b in enumerate(got["x3"]):
            res = C.simulate("nested", "sine", x0=(a, 0.0, b), t_final=C.T_FINAL, dt=C.DT)
            tail = res.t > C.TAIL_START + 1e-9
            e = res.x[tail, 0] - res.x1_ref[tail]
            direct = res.completed and float(np.sqrt(np.mean(e**2))) < C.TARGET
            assert got["ok"][i, j] == direct, (a, b)
    cell = 2.5 / 2 * 14.0 / 1
    assert got["area"] == pytest.approx(got["ok"].sum() * cell)


@pytest.mark.parametrize("omega", [1.0, 5.5])
def test_rest_error_first_order_is_the_F3_bias(omega):
    from maglev_sym.analysis.steady_state import first_order
    from maglev_sym.runtime.parameters import PlantParams

    p = PlantParams()
    alpha2 = p.m * p.g * p.r / p.J  # the angular term of (1): m g r / J
    coeff = 3 * alpha2 * math.cos(0.4) / omega**2
    assert first_order("nested", "m", omega=omega) == pytest.approx(coeff, rel=1e-4)
    assert first_order("nested", "Ce", omega=omega) == pytest.approx(-coeff, rel=1e-4)
    # an error in L does not move the rest point (it enters only through L x3')
    assert abs(first_order("nested", "L", omega=omega)) < 1e-6


def test_rest_error_is_zero_without_model_error():
    from maglev_sym.analysis.steady_state import rest_error

    for name in ("nested", "sliding", "lqr"):
        assert abs(rest_error(name, {})) < 1e-9


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="controller"):
        from maglev_sym.analysis.steady_state import rest_error

        rest_error("nope", {})
    with pytest.raises(ValueError):
        C.random_errors(True)


def test_demo_runs_the_comparison_unless_told_not_to(monkeypatch):
    from maglev_sym import cli
    from maglev_sym.cli import demo

    seen = []
    monkeypatch.setattr(demo, "run_demo",
                        lambda figures, docs, compare=True: seen.append(compare))
    for argv in (["demo"], ["demo", "--compare", "full"], ["demo", "--compare", "none"]):
        assert cli.main(argv) == 0
    assert seen == [True, "full", False]


def test_one_tracking_definition_for_the_comparison_and_the_sweeps(monkeypatch):
    """The comparison's tail RMS and RoA column and the sweeps' maps use the one window
    of analysis/tracking.py, the last sine period (kills the old split: 8 s in the
    comparison, 4 s in the sweeps, and a RoA sweep with a window of its own)."""
    from maglev_sym.analysis import sweeps as A
    from maglev_sym.analysis import tracking

    assert tracking.TAIL["sine"] == 8.0 == C.T_FINAL - C.TAIL_START == A.TAIL["sine"]
    assert C.TARGET == A.TOL_STRICT == tracking.TOL and C.T_FINAL == A.T_SINE
    sw = A.sweep_of("sine", controller="nested", axes={"x1_0": 0.4, "x3_0": 5.4655})
    assert (sw.t_final, sw.tail, sw.tol) == (C.T_FINAL, C.T_FINAL - C.TAIL_START, C.TARGET)
    seen = []

    def fake(sweep, **kw):
        seen.append(sweep)
        raise RuntimeError("stop")

    monkeypatch.setattr(C, "run_sweep", fake)  # the sweep runner as compare sees it
    with pytest.raises(RuntimeError, match="stop"):
        C.roa_area((C.Row("nested", "nested"),), grid=(2, 2), workers=1)
    assert (seen[0].t_final, seen[0].tail, seen[0].tol) == (sw.t_final, sw.tail, sw.tol)
    with pytest.raises(ValueError, match="reference"):
        tracking.tail_start("step")


# ------------------------------------------- random model errors, the gap crossing (from test_baselines)
def test_random_errors_are_seeded_uniform_within_five_percent():
    from maglev_sym.analysis import compare

    e = compare.random_errors()
    assert e.shape == (200, 4) and np.all(np.abs(e) <= 0.05)
    assert np.array_equal(e, compare.random_errors())  # seeded
    assert 0.04 < np.abs(e).max() and np.all(np.abs(e.mean(axis=0)) < 0.01)
    assert compare.random_errors(0).shape == (0, 4)
    for bad in (-1, 2.5, "3"):
        with pytest.raises(ValueError):
            compare.random_errors(bad)


def test_random_robustness_puts_each_error_on_its_parameter(monkeypatch):
    """A 'random' combination with only m +5 % gives the one-at-a-time m +5 % run, and
    one with only L -5 % the L -5 % run (same tail RMS): kills errors applied to the wrong
    parameters, to the plant instead of the controller, or not at all."""
    from maglev_sym.analysis import compare
    from maglev_sym.runtime.parameters import PlantParams

    monkeypatch.setattr(compare, "SAMPLE_PERIODS", (2e-3,))
    row = compare.ROWS[0]
    got = compare.random_robustness(row, np.array([[0.0, 0.05, 0.0, 0.0],
                                                   [0.0, 0.0, 0.0, -0.05]]))[2e-3]
    for r, kw in zip(got, ({"m": 0.05}, {"L": -0.05})):
        ref = compare.run_row(row, controller_params=PlantParams().perturbed(**kw),
                              sample_period=2e-3, u_max=compare.U_MAX)
        assert r["tail_rms"] is not None
        assert r["tail_rms"] == ref["tail_rms"] and r["status"] == ref["status"]
    exact = compare.run_row(row, sample_period=2e-3, u_max=compare.U_MAX)
    assert got[0]["tail_rms"] != exact["tail_rms"]


def test_a_swing_over_the_top_is_a_crossing_of_the_gap():
    """sin x1 = 0 at x1 = 0 *and* at x1 = pi: a beam that swings over the top went through
    the zero air gap too (kills the check x1 <= 0 alone, which let runs with a tail RMS of
    1e4 rad count as completed)."""
    from maglev_sym.analysis import compare

    assert compare.first_gap_crossing([0.4, 3.0, 3.2, 0.5]) == 2
    assert compare.first_gap_crossing([0.4, 0.1, -0.1]) == 2
    assert compare.first_gap_crossing([0.4, 0.0]) == 1
    assert compare.first_gap_crossing([0.4, 1.0, 3.1]) is None
    assert compare.first_gap_crossing([]) is None
