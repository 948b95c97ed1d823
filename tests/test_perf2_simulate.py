"""``simulate()``'s memoised fast path returns what a fresh call returns, never stale data.

``simulate`` reuses per-thread log blocks once no view of their previous logs is alive
(:class:`maglev_sym.runtime.c_memory.RunPool`), passes ctypes objects made once (defaults' addresses,
scalars) and caches the defaults' arrays.  Each test here would fail if a memo returned a
stale value: a kept result overwritten by a later run, a block reused while a view of it
lives, the metrics or the row count of the previous run showing through, a mutated input
array not re-read, or one thread's block used by another.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.c_memory import SimulatorRun
from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SineReference
from maglev_sym.runtime.simulation import simulate

X0 = (0.4, 0.0, 6.5)
FIELDS = ("t", "x", "u", "x1_ref", "energy")


def _snapshot(r):
    return {f: getattr(r, f).copy() for f in FIELDS}, dict(r.metrics), r.status_code


def _same(r, snap):
    logs, metrics, status = snap
    assert r.status_code == status
    assert r.metrics == metrics
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(r, f), logs[f], err_msg=f)


def _reference(x0, params=PAPER_PLANT, t_final=0.01, dt=1e-3):
    """The same run through the array API with a new block (no pool, no cached ctypes)."""
    lib = load_library()
    n = round(t_final / dt)
    status, run = lib.simulate(lib.controller_ids["nested"], lib.reference_ids["sine"],
                               np.array(x0), params.as_array(), params.as_array(),
                               NestedGains().as_array(), SineReference().as_array(), dt, n, 0,
                               math.inf, SimulatorRun(n + 1, 3))
    k = run.rows_written()
    return status, [a.copy() for a in run.logs(k)], run.metrics.tolist()


def _equals_reference(r, ref):
    status, logs, metrics = ref
    assert r.status_code == status
    for got, want in zip((r.t, r.x, r.u, r.x1_ref, r.energy), logs):
        np.testing.assert_array_equal(got, want)
    assert [r.metrics["final_error"], r.metrics["rms_error"], r.metrics["max_abs_u"]] == \
        metrics[:3]


def test_two_parameter_sets_give_their_own_answers_and_kept_results_stay():
    heavy = PAPER_PLANT.perturbed(m=0.1)
    a1 = simulate("nested", "sine", X0, t_final=0.01)
    snap = _snapshot(a1)
    b = simulate("nested", "sine", X0, t_final=0.01, params=heavy)
    a2 = simulate("nested", "sine", X0, t_final=0.01)
    _same(a1, snap)  # not overwritten by the later runs in a reused block
    _same(a2, snap)
    _equals_reference(a1, _reference(X0))
    _equals_reference(b, _reference(X0, heavy))
    assert not np.array_equal(a1.x, b.x)  # the perturbation matters: b is not a's answer


def test_many_kept_results_are_never_overwritten():
    kept = [simulate("nested", "sine", (0.4, 0.0, 6.0 + 0.1 * i), t_final=0.01)
            for i in range(12)]
    snaps = [_snapshot(r) for r in kept]
    for i in range(12):  # more runs than the pool keeps, while every result is alive
        simulate("nested", "sine", (0.3, 0.0, 5.0 + 0.1 * i), t_final=0.01)
    for r, s in zip(kept, snaps):
        _same(r, s)
    # a view of a result (not the result) keeps its block too
    view = simulate("nested", "sine", X0, t_final=0.01).x[:, 2]
    want = view.copy()
    for i in range(6):
        simulate("nested", "sine", (0.3, 0.0, 5.5 + 0.1 * i), t_final=0.01)
    np.testing.assert_array_equal(view, want)


def test_a_mutated_input_array_is_read_again():
    x0 = np.array([0.4, 0.0, 6.5])
    r1 = simulate("nested", "sine", x0, t_final=0.01)
    x0[2] = 5.0
    r2 = simulate("nested", "sine", x0, t_final=0.01)
    assert r1.x[0, 2] == 6.5 and r2.x[0, 2] == 5.0
    _equals_reference(r2, _reference((0.4, 0.0, 5.0)))


def test_a_free_block_is_reused_and_starts_clean():
    """Reuse happens (the fast path is exercised), and a reused block shows nothing of the
    previous run: a run the C refuses at once (no row, metrics untouched) gives what a new
    block gives (zeros), not the previous run's metrics."""
    lib = load_library()
    cid, rid = lib.controller_ids["nested"], lib.reference_ids["sine"]
    P, G, S = PAPER_PLANT.as_array(), NestedGains().as_array(), SineReference().as_array()
    addresses = [a.ctypes.data for a in (P, P, G, S)]
    status, metrics, logs = lib.simulate_logs(cid, rid, X0, addresses, 1e-3, 10, 0, math.inf)
    address = logs[0].ctypes.data
    assert status == 0 and len(logs[0]) == 11 and metrics[4] > 0
    del logs
    bad = lib.simulate_logs(cid, rid, X0, addresses, -1.0, 10, 0, math.inf)  # dt < 0
    fresh = lib.simulate_run(cid, rid, X0, addresses, -1.0, 10, 0, math.inf)
    assert bad[1] == fresh[1].metrics.tolist() == [0.0] * 5
    assert len(bad[2][0]) == fresh[1].rows_written() == 0
    assert bad[2][0].ctypes.data == address  # the block of the first run, reused
    assert bad[0] == fresh[0] != 0


def test_threads_get_their_own_blocks():
    expected = {i: _reference((0.4, 0.0, 5.0 + 0.2 * i)) for i in range(4)}
    errors = []

    def work(i):
        try:
            for _ in range(200):
                r = simulate("nested", "sine", (0.4, 0.0, 5.0 + 0.2 * i), t_final=0.01)
                _equals_reference(r, expected[i])
        except AssertionError as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors[0]
