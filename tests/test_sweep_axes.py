"""Every sweepable field: a sweep row equals a direct ``simulate()`` with that value, bitwise.

The cases are generated from the declarations, not from a hand table: every axis of
:data:`maglev_sym.sweeps.AXIS_NAMES` (the state components, each parameter of the
plant's Vector, each gain of every registered controller, each parameter of every
registered reference, ``Ts`` and ``u_max``) and the sweep's own simulation fields
(``t_final``, ``dt``).  A new plant parameter, gain or reference parameter is covered
with no edit here; a new *kind* of axis fails :func:`test_every_axis_has_a_case` until
it is mapped to ``simulate()`` in :func:`_simulate_kwargs`.

For each axis: a grid of the declared default and the candidate values the declarations
accept (constraints of the gain and reference vectors), from three starts, over every
controller and reference that have the axis; each row's status, final |e|, RMS e, max |u|, t_stop
(and, for a completed run, int u^2) must equal those of ``simulate()`` given the same
value through its own arguments (``params``, ``gains``, ``reference_params``, ``x0``,
``sample_period``, ``u_max``) -- an independent path to the C, which shares no code with
the sweep's block builder.  Some non-default value must change the result of at least
one row (else the case could not see a swapped axis).  Then the same with a random
(uniform) axis: the draws must be the documented stream of the axis and each row must
equal ``simulate()`` with its draw.

Kills (issue 26): R's perturbation applied to L in the block builder (a ``plant.L`` sweep
reported the same error for -0.3, 0 and +0.3), R's draw applied to L in the Monte Carlo
sampler, and every other swap of two axes of one group in either place (the mutants of
the ``sweeps`` group of ``make mutation``).
"""

from __future__ import annotations

import dataclasses
import math
import zlib

import numpy as np
import pytest

from maglev_sym import simulate
from maglev_sym.controllers import controllers
from maglev_sym.plants import default_plant
from maglev_sym.references import REFERENCES
from maglev_sym.runtime.parameters import PAPER_PLANT
from maglev_sym.sweeps import AXIS_NAMES, Sweep, expand, run_sweep, uniform, values
from maglev_sym.sweeps.definition import PAPER_X0
from maglev_sym.symbolic.equilibrium import equilibrium_current

T_FINAL, DT = 3.0, 1e-3
X0 = default_plant().default_initial_state()
STATES = tuple(f"{s.name}_0" for s in default_plant().state)
#: compared bitwise with simulate(); energy only for a completed run (docs: a stopped run's
#: sweep energy includes the RK4 stages of its failed step)
METRICS = ("final_error", "rms_error", "max_abs_u", "t_stop")
#: fields that are not a number with a declared default: their candidate values
#: (Ts = dt, one step held, is the shortest period: kills a multiple-of-dt check that
#: refuses k = 1; Ts = t_final, the longest, kills a length check that refuses it)
NON_NUMERIC = {"Ts": (0.0, (DT, 0.002, 0.005, T_FINAL)), "u_max": (math.inf, (3.0, 10.0))}


def _holders(axis: str) -> tuple[list[str], list[str]]:
    """(controllers, references) whose runs have ``axis``: for a gain the controllers
    declaring it (each alone: a sweep's gain axis must belong to all its controllers)."""
    group, _, name = axis.partition(".")
    every_c, every_r = list(controllers()), list(REFERENCES)
    if group == "gain":
        return [c for c in every_c if name in controllers()[c].gains.names], every_r
    if group == "ref":
        return every_c, [r for r in every_r if name in REFERENCES[r].vector.names]
    return every_c, every_r


def _default(axis: str, controller: str, reference: str) -> float:
    """The declared default of ``axis`` (from the registries, not from the sweep module)."""
    group, _, name = axis.partition(".")
    if axis in STATES:
        return X0[STATES.index(axis)]
    if group == "plant":
        return 0.0  # a relative perturbation
    if group == "gain":
        return getattr(controllers()[controller].gains_dataclass(), name)
    if group == "ref":
        return getattr(REFERENCES[reference].dataclass(), name)
    return NON_NUMERIC[axis][0]


def _candidates(axis: str, default: float) -> list[float]:
    if axis in NON_NUMERIC:
        return list(NON_NUMERIC[axis][1])
    if axis.startswith("plant."):
        return [0.3, -0.3, 0.15, -0.15]
    step = 0.2 * max(abs(default), 0.5)
    return [default + k * step for k in (1.0, -1.0, 0.5, -0.5, 2.0)]


def _others(axis: str, controller: str, reference: str) -> list[float]:
    """The defaults of the other fields of the axis's vector (gains, reference): values
    that meet or break its order constraints (t_i = t_f, beta = alpha...)."""
    group, _, name = axis.partition(".")
    if group == "gain":
        obj = controllers()[controller].gains_dataclass()
    elif group == "ref":
        obj = REFERENCES[reference].dataclass()
    else:
        return []
    return [getattr(obj, f.name) for f in dataclasses.fields(obj) if f.name != name]


#: the starts of every case but a state axis's, at the plant's default angle: its default
#: x0, at rest (the equilibrium current: most runs complete) and a current far above it
#: (a large error: the outer saturations act, so their levels are seen)
START_X3 = (X0[2], equilibrium_current(X0[0]), 8.0)
START = {"x3_0": values(*START_X3)}


def _sweep(axis, spec, ctrls, refs, **kw) -> Sweep:
    start = {} if axis in STATES else START
    return Sweep(controller=ctrls, reference=refs, t_final=T_FINAL, dt=DT,
                 axes={**start, axis: spec}, **kw)


def _simulate_accepts(axis, v, c, r) -> bool:
    try:
        simulate(c, r, **_simulate_kwargs(axis, v, c, r))
    except ValueError:
        return False
    return True


def _accepted(axis, ctrls, refs, default) -> list[float]:
    """The candidate values other than the default that the declarations accept for every
    holder (at least two).  The sweep must accept a value exactly when simulate() does
    (for every holder: the checks of the declared vectors, Ts and u_max)."""
    ok = []
    for v in _candidates(axis, default) + _others(axis, ctrls[0], refs[0]):
        try:
            expand(_sweep(axis, v, ctrls, refs))
            took = True
        except ValueError:
            took = False
        assert took == all(_simulate_accepts(axis, v, c, r) for c in ctrls for r in refs), \
            f"{axis} = {v!r}: the sweep {'accepts' if took else 'refuses'} it, simulate() not"
        if took and v != default and v not in ok:
            ok.append(v)
    assert len(ok) >= 2, f"{axis}: fewer than two accepted values among {_candidates(axis, default)}"
    if axis in NON_NUMERIC:  # valid by the contract (Ts = k dt <= t_final, k >= 1; u_max > 0)
        assert ok == list(NON_NUMERIC[axis][1]), f"{axis}: valid values refused"
    return ok


def _cases() -> list[tuple]:
    """(axis, controllers, references, values): values[0] the default.  A gain axis gets
    one case per controller declaring it (its default differs between controllers)."""
    out = []
    for axis in AXIS_NAMES:
        ctrls, refs = _holders(axis)
        groups = [[c] for c in ctrls] if axis.startswith("gain.") else [ctrls]
        for cs in groups:
            if axis.startswith("ref."):  # defaults are per reference as well
                for r in refs:
                    out.append((axis, cs, [r]))
            else:
                out.append((axis, cs, refs))
    return out


CASES = _cases()


def _ident(case) -> str:
    axis, cs, rs = case
    return f"{axis}[{cs[0] if len(cs) == 1 else 'all'}/{rs[0] if len(rs) == 1 else 'all'}]"


def _simulate_kwargs(axis: str, value: float, controller: str, reference: str,
                     x0=None) -> dict:
    """The arguments of ``simulate()`` that give ``axis`` the value ``value`` from the
    start ``x0`` (the rest: simulate's own defaults)."""
    group, _, name = axis.partition(".")
    kw = dict(t_final=T_FINAL, dt=DT, x0=x0)
    if axis in STATES:
        x0 = list(X0)
        x0[STATES.index(axis)] = value
        kw["x0"] = tuple(x0)
    elif group == "plant":
        kw["params"] = dataclasses.replace(
            PAPER_PLANT, **{name: getattr(PAPER_PLANT, name) * (1.0 + value)})
        kw["controller_params"] = PAPER_PLANT  # the controller keeps the nominal plant
    elif group == "gain":
        kw["gains"] = dataclasses.replace(controllers()[controller].gains_dataclass(),
                                          **{name: value})
    elif group == "ref":
        kw["reference_params"] = dataclasses.replace(REFERENCES[reference].dataclass(),
                                                     **{name: value})
    elif axis == "Ts":
        kw["sample_period"] = value if value > 0 else None
    elif axis == "u_max":
        kw["u_max"] = None if math.isinf(value) else value
    else:
        raise AssertionError(f"axis {axis!r}: no simulate() mapping; add one to _simulate_kwargs")
    return kw


def _start(t: dict, i: int, axis: str):
    """The start of row ``i`` of a case (None: the plant's default x0, for a state axis)."""
    if axis in STATES:
        return None
    assert (t["x1_0"][i], t["x2_0"][i]) == X0[:2] and t["x3_0"][i] in START_X3
    return (X0[0], X0[1], float(t["x3_0"][i]))


def _row(t: dict, i: int) -> tuple:
    """The compared results of row ``i`` (repr: NaN equals NaN)."""
    return tuple(repr(float(t[k][i])) for k in METRICS) + (int(t["status"][i]),)


def _check_row(t: dict, i: int, ref) -> None:
    """Row ``i`` of the sweep table ``t`` equals the simulate() result ``ref``, bitwise."""
    what = f"run {i} ({t['controller'][i]}, {t['reference'][i]})"
    assert int(t["status"][i]) == ref.status_code, what
    assert t["t_stop"][i] == ref.t_stop, what
    for k in ("final_error", "rms_error", "max_abs_u"):
        assert np.array_equal(t[k][i], ref.metrics[k], equal_nan=True), f"{what}: {k}"
    if ref.completed:
        assert t["energy"][i] == ref.metrics["energy"], f"{what}: energy"


@pytest.mark.parametrize("case", CASES, ids=[_ident(c) for c in CASES])
def test_grid_row_equals_simulate_with_that_value(case):
    """Kills an axis swapped with another of its group, dropped, or written to the wrong
    slot, in the block builder (c_block) or the expansion: the row would be a run with
    another value than simulate()'s."""
    axis, ctrls, refs = case
    default = _default(axis, ctrls[0], refs[0])
    vals = [default] + _accepted(axis, ctrls, refs, default)
    t = run_sweep(_sweep(axis, values(*vals), ctrls, refs), workers=1, progress=False).table
    n = len(vals)
    starts = 1 if axis in STATES else len(START_X3)
    assert len(t["run"]) == len(ctrls) * len(refs) * starts * n
    changed = [False] * n
    for i in range(len(t["run"])):
        c, r, v = str(t["controller"][i]), str(t["reference"][i]), vals[i % n]
        assert (c, r) == (ctrls[i // (n * starts * len(refs))],
                          refs[(i // (n * starts)) % len(refs)])
        assert t[axis][i] == v, f"run {i}: column {axis} holds {t[axis][i]!r}, swept {v!r}"
        kw = _simulate_kwargs(axis, v, c, r, _start(t, i, axis))
        _check_row(t, i, simulate(c, r, **kw))
        changed[i % n] |= _row(t, i) != _row(t, i - i % n)
    # the case can see a lost or swapped value only if a value changes some run (a
    # saturation level acts only in part of the range its constraints allow)
    assert any(changed[1:]), f"{axis}: values {vals[1:]} change no run; choose others"


#: a sample period is a multiple of dt: Ts is a grid axis only
RANDOM_CASES = [c for c in CASES if c[0] != "Ts"]


@pytest.mark.parametrize("case", RANDOM_CASES, ids=[_ident(c) for c in RANDOM_CASES])
def test_random_row_equals_simulate_with_its_draw(case):
    """Kills the Monte Carlo sampler applying one axis's draw (or stream) to another:
    the drawn column must be the axis's own seeded stream, ``numpy.random.default_rng([seed,
    crc32(axis name)])`` (the documented reproducibility of a seeded sweep), and each row
    must equal simulate() with its draw."""
    axis, ctrls, refs = case
    if axis == "u_max":
        lo, hi = 3.0, 10.0
    else:
        default = _default(axis, ctrls[0], refs[0])
        lo, hi = sorted((default, _accepted(axis, ctrls, refs, default)[0]))
    samples, seed = 2, 5
    sw = _sweep(axis, uniform(lo, hi), ctrls, refs, samples=samples, seed=seed)
    t = run_sweep(sw, workers=1, progress=False).table
    n = len(t["run"])
    draws = np.random.default_rng([seed, zlib.crc32(axis.encode())]).uniform(lo, hi, n)
    assert np.array_equal(t[axis], draws), f"{axis}: not the axis's own stream"
    for i in range(n):
        c, r = str(t["controller"][i]), str(t["reference"][i])
        kw = _simulate_kwargs(axis, float(draws[i]), c, r, _start(t, i, axis))
        _check_row(t, i, simulate(c, r, **kw))


def test_every_axis_has_a_case():
    """Kills a case generator that skips an axis (every axis name, every holder)."""
    assert {a for a, _, _ in CASES} == set(AXIS_NAMES)
    for axis in AXIS_NAMES:
        ctrls, refs = _holders(axis)
        assert ctrls and refs, axis
        _simulate_kwargs(axis, _default(axis, ctrls[0], refs[0]), ctrls[0], refs[0])  # mapped
    gains = {(c[0], a) for a, c, _ in CASES if a.startswith("gain.")}
    assert gains == {(c, f"gain.{g}") for c, ctl in controllers().items()
                     for g in ctl.gains.names}


def test_two_random_axes_get_independent_draws():
    """Kills a sampler that gives two axes of one sweep the same stream (the draw of R
    applied to L): every random axis of one sweep is its own stream, unchanged by the
    presence of the others."""
    plant_axes = [a for a in AXIS_NAMES if a.startswith("plant.")]
    both = expand(Sweep(axes={a: uniform(-0.1, 0.1) for a in plant_axes}, samples=4, seed=3))
    for a in plant_axes:
        alone = expand(Sweep(axes={a: uniform(-0.1, 0.1)}, samples=4, seed=3))
        assert np.array_equal(both[a], alone[a]), a
    cols = [tuple(both[a]) for a in plant_axes]
    assert len(set(cols)) == len(cols), "two random axes drew the same values"


def test_defaults_equal_simulate_defaults():
    """Kills a sweep default (plant, gains, reference, Ts, u_max) that differs from
    simulate()'s own, and a sweep x0 that is not its documented default, the paper's
    (simulate()'s own default x0 is at rest at the reference's start: issue 24): a sweep
    with no axis equals simulate() with only x0 = the paper's."""
    ctrls, refs = list(controllers()), list(REFERENCES)
    t = run_sweep(Sweep(controller=ctrls, reference=refs, t_final=T_FINAL, dt=DT), workers=1,
                  progress=False).table
    for i in range(len(t["run"])):
        c, r = str(t["controller"][i]), str(t["reference"][i])
        _check_row(t, i, simulate(c, r, x0=PAPER_X0, t_final=T_FINAL, dt=DT))


@pytest.mark.parametrize("t_final,dt", [(2.0, 2e-3), (1.5, 5e-4)])
def test_horizon_and_step_equal_simulate(t_final, dt):
    """Kills a sweep that runs another horizon or step than its definition's."""
    sw = Sweep(controller=list(controllers()), reference=list(REFERENCES), t_final=t_final,
               dt=dt, axes={"x1_0": 0.4, "x3_0": equilibrium_current(0.4)})
    t = run_sweep(sw, workers=1, progress=False).table
    for i in range(len(t["run"])):
        c, r = str(t["controller"][i]), str(t["reference"][i])
        _check_row(t, i, simulate(c, r, (0.4, 0.0, equilibrium_current(0.4)), t_final=t_final,
                                  dt=dt))


def test_equilibrium_current_axis_equals_simulate_from_that_state():
    """Kills a wrong equilibrium current (x3_0 = 'equilibrium') or one paired with another
    row's angle."""
    x1 = [0.2, 0.4, 0.6]
    sw = Sweep(controller=list(controllers()), reference="sine", t_final=T_FINAL, dt=DT,
               axes={"x1_0": values(*x1), "x3_0": "equilibrium"})
    t = run_sweep(sw, workers=1, progress=False).table
    for i in range(len(t["run"])):
        a = x1[i % len(x1)]
        assert t["x1_0"][i] == a
        np.testing.assert_allclose(t["x3_0"][i], equilibrium_current(a), rtol=1e-12)
        c = str(t["controller"][i])
        _check_row(t, i, simulate(c, "sine", (a, 0.0, float(t["x3_0"][i])), t_final=T_FINAL,
                                  dt=DT))


def test_no_double_angle_has_a_zero_cosine():
    """Premise of the equivalence of the mutant ``np.cos(x1) < 0 -> <= 0`` in the
    equilibrium-current check (tests/mutation/survivors.py): cos x = 0 only at odd
    multiples of pi/2, which are irrational, and the doubles nearest them have a cosine of
    about 1e-16 or more (a normal number, which an accurate cos does not round to 0), so
    both comparisons agree for every double x1.  Checked on the 2001 doubles around each
    odd multiple of pi/2 up to 100 pi."""
    for k in range(-100, 100):
        x = np.float64((k + 0.5) * np.pi)
        near = [x]
        for direction in (np.inf, -np.inf):
            y = x
            for _ in range(1000):
                y = np.nextafter(y, direction)
                near.append(y)
        assert np.all(np.cos(np.array(near)) != 0.0), k
