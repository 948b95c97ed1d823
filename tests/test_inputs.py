"""Every bad argument of ``simulate()`` is a ValueError naming it, before any C call
(issue 15 items 1-2); real numbers of every NumPy flavour are accepted; run sizes are
checked against the C long and memory; the fast path returns what the slow one did.

Each test's docstring names the bug (observed on an older main) or the mutant it kills.
"""

from __future__ import annotations

import math
import re
import tracemalloc

import numpy as np
import pytest

import maglev_sym as ms
from maglev_sym.runtime import arguments, simulation
from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SineReference

X0 = (0.4, 0.0, 5.4655)
BASE = dict(controller="nested", reference="sine", x0=X0, t_final=0.5, dt=1e-3)

# (changed arguments, regex the message must match: the argument's name and why)
BAD = [
    (dict(controller_params=NestedGains()), r"controller_params must be a PlantParams.*"
                                            r"got NestedGains"),
    (dict(controller_params="x"), r"controller_params must be a PlantParams.*got str"),
    (dict(params=0), r"params must be a PlantParams.*got int 0"),
    (dict(params=[]), r"params must be a PlantParams.*got list"),
    (dict(gains=0), r"gains of the nested controller must be a NestedGains"),
    (dict(gains=ms.SlidingGains()), r"gains of the nested controller must be a NestedGains"),
    (dict(reference_params=()), r"reference_params of 'sine' must be a SineReference"),
    (dict(sample_period="abc"), r"sample_period must be a real number, got str"),
    (dict(sample_period=1e300), r"sample_period = 1e\+300 s is longer than the run"),
    (dict(sample_period=9.3e15), r"sample_period = .* is longer than the run"),
    (dict(sample_period=0.0), r"sample_period must be > 0"),
    (dict(sample_period=True), r"sample_period must be a real number, got the bool"),
    (dict(u_max="5"), r"u_max must be a real number, got str"),
    (dict(u_max=math.inf), r"u_max must be finite"),
    (dict(u_max=math.nan), r"u_max must be finite"),
    (dict(u_max=0), r"u_max must be > 0"),
    (dict(controller=["nested"]),
     "controller must be one of " + re.escape(str(list(ms.controllers.controllers())))),
    (dict(reference=1), r"reference must be one of"),
    (dict(plant=["beam_balance"]), r"plant must be a registered plant name"),
    (dict(x0=(0.4 + 1j, 0.0, 5.4655)), r"x0\[0\] must be a real number, got complex"),
    (dict(x0=(True, 0.0, 5.4655)), r"x0\[0\] must be a real number, got the bool"),
    (dict(x0=np.array([X0])), r"x0 must be 3 finite real numbers.*shape \(1, 3\)"),
    (dict(x0=np.array(X0, dtype=complex)), r"x0 must be 3 finite real numbers.*complex"),
    (dict(x0=(0.4, 0.0)), r"x0 must be 3 finite real numbers.*got 2 values"),
    (dict(x0="abc"), r"x0 must be 3 finite real numbers.*got str"),
    (dict(x0=(0.4, math.inf, 5.0)), r"x0 must be 3 finite real numbers"),
    (dict(x0=np.array([0.4, math.nan, 5.0])), r"x0 must be 3 finite real numbers"),
    (dict(t_final=True), r"t_final must be a real number, got the bool True"),
    (dict(t_final="1"), r"t_final must be a real number, got str"),
    (dict(t_final=-1.0), r"t_final must be >= 0"),
    (dict(t_final=np.array([0.5])), r"t_final must be a real number, got ndarray"),
    (dict(dt=np.bool_(True)), r"dt must be a real number, got the bool"),
    (dict(dt=1e-3 + 0j), r"dt must be a real number, got complex"),
    (dict(dt=math.nan), r"dt must be finite"),
    (dict(t_final=10**400), r"t_final must be a finite real number"),
    (dict(omega=True), r"omega must be a real number, got the bool"),
    (dict(omega=-1.0), r"omega must be > 0"),
    (dict(backend=1), r"backend must be one of 'c', 'python', .*got 1"),
    (dict(form=1), r"form must be 'derived' or 'printed', got 1"),
]


@pytest.mark.parametrize("changes,message", BAD, ids=[str(c) for c, _ in BAD])
def test_bad_argument_is_a_value_error_naming_it(changes, message):
    """Kills every removed or weakened check: before the fix these ran with the paper's
    values (params=0, gains=0, reference_params=()), ran continuous control
    (sample_period=1e300 overflowed to hold 0), read past a 4-value gain array in C
    (controller_params=NestedGains()), or raised TypeError/AttributeError."""
    kw = dict(BASE, **changes)
    with pytest.raises(ValueError, match=message):
        ms.simulate(**kw)


@pytest.mark.parametrize("changes", [
    dict(t_final=np.float32(0.5)), dict(dt=np.array(1e-3)), dict(t_final=np.int64(1)),
    dict(u_max=np.float64(30.0)), dict(x0=np.array(X0)), dict(x0=list(X0)),
    dict(x0=(np.float64(0.4), np.array(0.0), 5.4655)), dict(sample_period=np.array(5e-3)),
    dict(omega=np.float32(1.0))])
def test_numpy_scalars_and_0d_arrays_are_accepted_and_mean_their_value(changes):
    """Kills a check that refuses NumPy reals (np.float32 t_final and a 0-d dt were refused
    with a confusing message) or converts them wrongly: the run equals the one given the
    same values as Python floats."""
    as_floats = {k: (tuple(float(v) for v in val) if k == "x0" else float(val))
                 for k, val in changes.items()}
    a = ms.simulate(**dict(BASE, **changes))
    b = ms.simulate(**dict(BASE, **as_floats))
    assert a.status == b.status and np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)


def test_only_none_selects_the_defaults():
    """Kills ``params or default`` style fallbacks: None gives the paper's values (the run
    equals the one with the paper's objects passed explicitly)."""
    a = ms.simulate(**BASE)
    b = ms.simulate(**BASE, params=PAPER_PLANT, gains=NestedGains(),
                    reference_params=SineReference(), controller_params=PAPER_PLANT)
    assert np.array_equal(a.x, b.x)


def test_x0_is_copied_so_changing_the_callers_array_changes_nothing():
    """Kills a fast path that keeps a view of the caller's x0 (or caches it by identity)."""
    x0 = np.array(X0)
    a = ms.simulate(**dict(BASE, x0=x0))
    x0[0] = 0.3
    b = ms.simulate(**dict(BASE, x0=np.array(X0)))
    assert np.array_equal(a.x, b.x) and a.x[0, 0] == 0.4


def test_huge_run_is_refused_before_allocating():
    """``t_final=1e9`` raised MemoryError (7 TiB of logs) and ``1e300 / 1e-300`` 'Maximum
    allowed dimension exceeded'; kills the removal of the size checks (which would
    allocate or fail with another exception).  Bounded by memory, not by time: the three
    refusals together allocate less than 10 MB (tracemalloc)."""
    tracemalloc.start()
    with pytest.raises(ValueError, match=r"1000000000000 steps.*\(56000000000056 bytes\)"):
        ms.simulate(**dict(BASE, t_final=1e9))
    with pytest.raises(ValueError, match=r"t_final / dt = inf steps.*C long"):
        ms.simulate(**dict(BASE, t_final=1e300, dt=1e-300))
    with pytest.raises(ValueError, match=r"steps is more than the simulator's limit"):
        ms.simulate(**dict(BASE, t_final=1e19, dt=1.0))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 10e6


def test_memory_limit_is_a_fraction_of_available_memory(monkeypatch):
    """Kills an off-by-one or inverted comparison in check_run_size: a log one byte over
    the limit is refused, one at the limit accepted (limit patched to 100 MiB)."""
    monkeypatch.setattr(arguments, "memory_limit", lambda: 100 * 2**20)
    per_step = (4 + 3) * 8
    n_at = 100 * 2**20 // per_step - 1  # (n + 1) rows <= limit
    arguments.check_run_size(n_at, 3)
    with pytest.raises(ValueError, match="memory"):
        arguments.check_run_size(n_at + 2, 3)
    monkeypatch.undo()
    assert 2**20 < arguments.memory_limit()  # a real number of bytes from os.sysconf


def test_hold_range_is_checked_without_t_final():
    """hold_of is public: without t_final, a period of 1e300 s must not reach int() (it
    overflowed the C long to 0 = continuous control); kills removing the range check."""
    with pytest.raises(ValueError, match="C long"):
        arguments.hold_of(1e300, 1e-3)
    assert arguments.hold_of(5e-3, 1e-3) == 5
    assert arguments.hold_of(None, 1e-3) == 0


def test_worker_thread_path_gives_the_direct_result(monkeypatch):
    """Kills a thread path that loses or corrupts the result: with THREAD_STEPS = 0 every
    run goes through the worker thread; the trajectory is identical."""
    direct = ms.simulate(**dict(BASE, sample_period=5e-3))
    monkeypatch.setattr(simulation, "THREAD_STEPS", 0)
    threaded = ms.simulate(**dict(BASE, sample_period=5e-3))
    assert threaded.status == direct.status
    assert np.array_equal(threaded.x, direct.x) and np.array_equal(threaded.energy, direct.energy)


@pytest.mark.parametrize("x0,kw", [(X0, {}), ((-0.1, 0.0, 0.5), dict(reference="bezier",
                                                                      t_final=10.0)),
                                   (X0, dict(sample_period=5e-3, u_max=20.0)),
                                   ((0.0, 0.0, 0.5), {})])
def test_metrics_are_those_of_the_returned_trajectory(x0, kw):
    """The C backend's metrics (now taken from the C simulator) must be the documented
    functions of the returned rows, computed here with NumPy; kills a wrong index into the
    C metrics or counting rows past a stop.  Cases: completed, stopped (zero current),
    sampled with a voltage limit, stopped at t = 0 (no rows: nan)."""
    res = ms.simulate(**dict(BASE, x0=x0, **kw))
    e = res.x[:, 0] - res.x1_ref
    if len(e) == 0:
        assert all(math.isnan(res.metrics[k]) for k in ("final_error", "rms_error",
                                                         "max_abs_u"))
        assert res.metrics["energy"] == 0.0
        return
    expect = {"final_error": abs(e[-1]), "rms_error": math.sqrt(np.mean(e**2)),
              "max_abs_u": np.max(np.abs(res.u)), "energy": res.energy[-1]}
    for k, v in expect.items():
        assert res.metrics[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k


def test_python_backend_checks_the_same_arguments():
    """Kills checks that only guard the C path."""
    with pytest.raises(ValueError, match="params must be a PlantParams"):
        ms.simulate(**dict(BASE, backend="python", params=0))
    with pytest.raises(ValueError, match="sample_period must be a real number"):
        ms.simulate(**dict(BASE, backend="python", sample_period="abc"))


def test_bindings_simulator_calls_check_shapes_and_counts(lib):
    """The ctypes layer is public too: arrays of the wrong length/shape would be read past
    their end by the C (the heap-buffer-overflow of issue 15), a count beyond the C long
    would wrap.  Kills the removal of any of these checks."""
    P, G, S = PAPER_PLANT.as_array(), NestedGains().as_array(), SineReference().as_array()
    x0 = np.array(X0)
    with pytest.raises(ValueError, match="plant_ctrl must have 8 values, got 4"):
        lib.simulate(0, 1, x0, P, G, G, S, 1e-3, 10, 0, math.inf)
    with pytest.raises(ValueError, match="n_steps must be an integer in"):
        lib.simulate(0, 1, x0, P, P, G, S, 1e-3, -1, 0, math.inf)
    with pytest.raises(ValueError, match="hold must be an integer in"):
        lib.simulate(0, 1, x0, P, P, G, S, 1e-3, 10, 2**70, math.inf)
    with pytest.raises(ValueError, match="controller must be a C id"):
        # the first id past the registry (a C id is a position in it)
        lib.simulate(len(ms.controllers.controllers()), 1, x0, P, P, G, S, 1e-3, 10, 0, math.inf)
    k2 = lambda a: np.tile(a, (2, 1))  # noqa: E731
    with pytest.raises(ValueError, match=r"gains must have shape \(k, 4\)"):
        lib.simulate_batch(0, 1, k2(x0), k2(P), k2(P), k2(G)[:, :3], k2(S), 1e-3, 10, 0, math.inf)
    with pytest.raises(ValueError, match=r"refp must have shape \(k, 3\)"):
        lib.simulate_batch(0, 1, k2(x0), k2(P), k2(P), k2(G), S, 1e-3, 10, 0, math.inf)
    out, st = lib.simulate_batch(0, 1, k2(x0), k2(P), k2(P), k2(G), k2(S), 1e-3, 10.0, 0, math.inf)
    assert out.shape == (2, 5) and list(st) == [0, 0]
