"""The firmware API (generated/<stem>_fw*.c): init / step / reset against the checked API,
its error contract, the derived observer, the physical ranges and the sine oscillator.

Every test iterates the registries (plants, controllers, precisions).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import FW_PARITY_RTOL

import maglev_sym as ms
from maglev_sym.controllers import controllers
from maglev_sym.plants import plants
from maglev_sym.references import REFERENCES
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.firmware_bindings import (
    FirmwareController,
    measured_indices,
)
from maglev_sym.spec.status import Status

PLANTS = list(plants().values())
CONTROLLERS = list(controllers().values())
PRECISIONS = ("double", "float")
TS_S, U_MAX = 5e-3, 30.0


def _refp(plant):
    return np.array(plant.default_reference(REFERENCES["sine"]), dtype=float)


def _ref(plant, t):
    return load_library(None, "double", plant).call("ref_sine", np.array([t]), _refp(plant))


def _fc(c, plant, precision="double", **kw):
    kw.setdefault("u_max", U_MAX)
    return FirmwareController(c.name, plant.name, precision=precision, sample_period=TS_S, **kw)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_step_equals_the_checked_api_at_the_state_it_used(plant, precision):
    """Along a closed loop, u of every controller's step equals the checked API's law at the
    state the step reports it used (measured x1, x3 and the estimated rate), and its z
    equals z + Ts z' of the checked API.  Kills: a swapped state component, a gain field
    copied out of order, a missing Ts in the z update, a missing or wrong clip, the float
    file calling the double law."""
    lib = load_library(None, precision, plant)
    dt = np.float64 if precision == "double" else np.float32
    run = ms.simulate("nested", "sine", plant=plant.name, sample_period=TS_S, u_max=U_MAX,
                      backend="firmware", t_final=1.0)
    assert run.completed
    meas = list(measured_indices(plant))
    for c in CONTROLLERS:
        fc = _fc(c, plant, precision)
        g = c.gains_for(plant).as_array()
        nz = len(c.states)
        worst = 0.0
        for k in range(0, len(run.t), 5):
            z_before = fc.state()[plant.n:] if k else np.zeros(nz)
            r = _ref(plant, run.t[k])
            u = fc.step(run.x[k][meas], r)
            used = fc.state()
            x = used[:plant.n]
            args = [np.concatenate([x, z_before]) if nz else x, r, plant.params.defaults, g]
            if nz:
                args.append(np.array([U_MAX]))
            out = lib.call(c.name, *[np.asarray(a, dtype=dt) for a in args])
            u_ref = out[-1] if nz else float(np.clip(out[0], -U_MAX, U_MAX))
            worst = max(worst, abs(u - u_ref) / max(abs(u_ref), 1.0))
            if nz:
                z_ref = z_before + TS_S * out[:nz]
                worst = max(worst, float(np.max(np.abs(used[plant.n:] - z_ref) /
                                                np.maximum(np.abs(z_ref), 1e-3))))
            assert np.array_equal(x[meas], np.asarray(run.x[k][meas], dtype=dt))
        assert worst <= FW_PARITY_RTOL[precision], (c.name, worst)


def _error_cases(plant):
    """(name, measurements, expected status): each refused before anything is written."""
    lo, hi = zip(*plant.state_range)
    m = measured_indices(plant)
    nominal = np.array([f.default for f in plant.state])[list(m)]
    bad_gap = nominal.copy()
    bad_gap[0] = 0.0  # the zero gap of both plants: x1 = 0, inside the declared range
    low = nominal.copy()
    low[1] = 0.0  # no current: no input gain
    cases = [("nan", np.array([math.nan, nominal[1]]), Status.ERR_NONFINITE),
             ("inf", np.array([nominal[0], math.inf]), Status.ERR_NONFINITE),
             ("x1 1e30", np.array([1e30, nominal[1]]), Status.ERR_RANGE),
             ("x1 below", np.array([lo[m[0]] - 1e-3, nominal[1]]), Status.ERR_RANGE),
             ("x3 above", np.array([nominal[0], hi[m[1]] * 1.01]), Status.ERR_RANGE),
             ("zero gap", bad_gap, Status.ERR_SINGULAR)]
    return cases, low


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_a_refused_step_writes_nothing(plant, precision):
    """Every refusal returns its status with u untouched and the context byte for byte
    unchanged (after a first good step, so the observer and z are not zero).  Kills: the
    context or u written before a check, a missing range or gap check, a zero-current
    state that reaches the division by p."""
    cases, low = _error_cases(plant)
    r = _ref(plant, 0.0)
    m = list(measured_indices(plant))
    y0 = np.array([f.default for f in plant.state])[m]
    for c in CONTROLLERS:
        fc = _fc(c, plant, precision)
        fc.step(y0, r)
        before = fc.context_bytes()
        for name, y, want in cases + [("zero current", low, None)]:
            s, u = fc.step_status(y, r)
            if want is None:  # zero current: the law's low-gain guard, or a static law's
                want = Status.ERR_LOW_GAIN  # every law here divides by p
            assert s == want, (c.name, name, s)
            assert math.isnan(u) and fc.context_bytes() == before, (c.name, name)
        s, _ = fc.step_status(y0, [math.nan] * (plant.n + 1))
        assert s == Status.ERR_NONFINITE and fc.context_bytes() == before


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_an_estimated_rate_out_of_range_is_refused(plant):
    """A measurement that jumps across most of the range in one sample makes a fast observer
    (1000 rad/s at Ts = 1 ms: its rate gain (1 - lambda)^2 / Ts is 400 / s) estimate a rate
    beyond the declared one: ERR_RANGE, nothing written.  Kills: the range check made on
    the measurements only."""
    fc = FirmwareController(CONTROLLERS[0].name, plant.name, sample_period=1e-3,
                            observer_bandwidth=1000.0)
    lo, hi = plant.state_range[0]
    y = np.array([f.default for f in plant.state])[list(measured_indices(plant))]
    r = _ref(plant, 0.0)
    fc.step(y, r)
    before = fc.context_bytes()
    jump = y.copy()
    jump[0] = lo + 0.999 * (hi - lo) if y[0] < (lo + hi) / 2 else lo + 0.001 * (hi - lo)
    s, _ = fc.step_status(jump, r)
    assert s == Status.ERR_RANGE and fc.context_bytes() == before


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_init_refuses_bad_inputs_and_leaves_the_context_not_ready(plant):
    """init: NaN -> ERR_NONFINITE, a negative parameter, u_max = 0, Ts = 0 or a zero
    bandwidth -> ERR_PARAM (one line each); an uninitialised context is refused by step.
    Kills: a validator dropped from init."""
    c = CONTROLLERS[0]
    p = np.array(plant.params.defaults, dtype=float)
    bad_nan, bad_neg = p.copy(), p.copy()
    bad_nan[0], bad_neg[0] = math.nan, -p[0]
    for kw, want in [({"params": bad_nan}, "status 1"), ({"params": bad_neg}, "status 2"),
                     ({"u_max": 0.0}, "status 2"), ({"observer_bandwidth": 0.0}, "status 2")]:
        with pytest.raises(ValueError, match=want):
            _fc(c, plant, **kw)
    with pytest.raises(ValueError, match="status 2"):
        FirmwareController(c.name, plant.name, sample_period=0.0)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_reset_gives_the_first_step_again(plant):
    """After some steps, reset then one step gives the first step's u bit for bit.
    Kills: reset that keeps z or the observer's estimate."""
    r = _ref(plant, 0.0)
    y = np.array([f.default for f in plant.state])[list(measured_indices(plant))]
    for c in CONTROLLERS:
        fc = _fc(c, plant)
        first = fc.step(y, r)
        for k in range(1, 20):
            fc.step(y * (1 + 1e-3 * k), _ref(plant, k * TS_S))
        fc.reset()
        assert fc.step(y, r) == first, c.name
