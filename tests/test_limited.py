"""The runtime physical limits: ``<prefix><ctrl>_limited(x, ref, plant, gains, limits, out)``.

``limits = (gap_min, p_min, u_max, i_min)`` (maglev_sym/codegen/limits.py; the current
bound i_min is tested in test_limited_current.py; the statuses and values of every
``<ctrl>_limited`` of every plant at random points, with limits around each point's own
gap, p and current, are in test_parity.py).  References are
independent of the C: the gap sin x1 and the input gain p = 2 alpha1 x3 / (L sin^2 x1)
are typed in from the paper's plant (1) (as in test_low_gain_boundary.py), the control
law u is the SymPy expression evaluated by Python, and the plain C function (whose own
tests pin it) is the bitwise reference of the default limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from maglev_sym.codegen.kinds import limits_vector, state_key
from maglev_sym.controllers import controllers, default_gains
from maglev_sym.plants import get_plant, plants
from maglev_sym.runtime.bindings import MaglevStatusError, load_library
from maglev_sym.runtime.limits import call_limited, limits_class, limits_values
from maglev_sym.runtime.parameters import PAPER_PLANT
from maglev_sym.runtime.ticks import call_ticks
from maglev_sym.symbolic.flatness import derive

CONTROLLERS = list(controllers())
STATEFUL = {n for n, c in controllers().items() if c.states}
REF = np.array([0.2, 0.1, -0.3, 0.05])
SENTINEL = 12345.0
#: relative margin around a boundary: far above the rounding of gap and p in each precision
MARGIN = {"double": 1e-9, "float": 1e-3}


@pytest.fixture(scope="module", params=["double", "float"])
def libp(request):
    return load_library(precision=request.param)


def _state(name, x):
    """The argument state of ``name``: x, or (x, z) with z = 0.01 for a stateful controller."""
    return list(x) + [0.01] * len(controllers()[name].states)


def _gains(plant, name):
    return default_gains(name, plant).as_array()


def _plain(lib, name, x, ref, params, gains, u_max=math.inf):
    extra = [[u_max]] if name in STATEFUL else []
    return lib.call_status(name, x, ref, params, gains, *extra, fill=SENTINEL)


def _limited(lib, name, x, ref, params, gains, limits):
    return lib.call_status(f"{name}_limited", x, ref, params, gains, limits, fill=SENTINEL)


def hand_gap_and_p(x):
    """|sin x1| and |p| of the paper's plant (1) at x (typed in, not derived)."""
    p = PAPER_PLANT
    a1 = p.Ce / (p.J * p.l**2)
    s = math.sin(x[0])
    return abs(s), abs(2 * a1 * x[2] / (p.L * s * s))


def test_every_controller_has_its_limited_entry_point(lib):
    """Generated from the registry: a controller without one (or a function list typed by
    hand) fails."""
    man = lib.manifest
    names = {f["name"] for f in man["functions"]}
    for name, c in controllers().items():
        assert f"maglev_{name}_limited" in names
        f = lib.functions[f"{name}_limited"]
        assert f["args"] == [state_key(c), "ref", "plant", name, "limits"]
        assert f["outputs"] == [f"{z.name}dot" for z in c.states] + ["u"]
    # the layout is the contract: i_min appended, indices 0-2 unchanged
    assert [x["name"] for x in man["vectors"]["limits"]["fields"]] == ["gap_min", "p_min",
                                                                       "u_max", "i_min"]


@pytest.mark.parametrize("plant_name", list(plants()))
@pytest.mark.parametrize("precision", ["double", "float"])
def test_default_limits_equal_the_plain_function_bitwise(plant_name, precision, rng):
    """Kills: a changed default of gap_min, p_min or u_max in limits_vector (e.g. p_min =
    1e-5: the states with 1e-6 <= |p| < 1e-5 then give 4 instead of 0), a guard of the
    limited kernel reading the wrong field, a finite default voltage limit, a nonzero
    default i_min (the small currents, either sign, then give 4 where the plain gives 0)."""
    plant = get_plant(plant_name)
    lib = load_library(precision=precision, plant=plant_name)
    params = plant.params.defaults
    dflt = limits_vector(plant).defaults
    assert list(dflt) == [plant.gap_threshold.value, plant.p_threshold.value, math.inf, 0.0]
    x0 = np.array([f.default for f in plant.state])
    th = plant.gap_threshold.value
    states = [x0 * (1 + 0.05 * rng.standard_normal(len(x0))) for _ in range(8)]
    # the gap around its threshold (sin x1 ~ x1 there), the current over 14 decades
    states += [np.r_[th * f, x0[1:]] for f in (0.5, 0.9, 0.999, 1.001, 1.1, 2.0)]
    states += [np.r_[x0[:-1], c] for c in np.r_[0.0, np.logspace(-14, 0, 43)]]
    states += [np.r_[x0[:-1], c] for c in np.r_[-0.0, -np.logspace(-14, 0, 15)]]
    ref = list(load_library(plant=plant_name).call("flat_map", x0, params)) + [0.0]
    seen = set()
    for name in CONTROLLERS:
        g = _gains(plant, name)
        for x in states:
            xa = _state(name, x)
            s0, o0 = _plain(lib, name, xa, ref, params, g)
            s1, o1 = _limited(lib, name, xa, ref, params, g, dflt)
            assert s0 == s1 and o0.tobytes() == o1.tobytes(), (name, x, s0, s1, o0, o1)
            seen.add(s0)
    assert {0, 3, 4} <= seen  # the boundaries were reached


@pytest.mark.parametrize("name", CONTROLLERS)
def test_gap_and_p_boundaries_give_0_3_4(libp, name):
    """Just inside / outside gap_min and p_min: 0 / 3 and 0 / 4, the gap check first.

    Kills: a swapped comparison (> for <), the gap and p fields swapped in the guards, a
    guard still reading the fixed macro."""
    eps = MARGIN[libp.precision]
    params, g = PAPER_PLANT.as_array(), _gains(get_plant("beam_balance"), name)
    for x in ([0.3, 0.1, 0.6], [-0.7, 0.2, 1.1], [1.2, -0.1, 0.05]):
        gap, p = hand_gap_and_p(x)
        xa = _state(name, x)
        cases = {(gap * (1 - eps), 1e-6): 0, (gap * (1 + eps), 1e-6): 3,
                 (1e-6, p * (1 - eps)): 0, (1e-6, p * (1 + eps)): 4,
                 (gap * (1 + eps), p * (1 + eps)): 3}
        for (gmin, pmin), want in cases.items():
            s, out = _limited(libp, name, xa, REF, params, g, [gmin, pmin, math.inf, 0.0])
            assert s == want, (name, x, gmin, pmin, s)
            if s != 0:
                assert np.all(out == SENTINEL), (name, x, out)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_invalid_limits_are_status_2_and_write_nothing(libp, name):
    """NaN, +-0, negative, subnormal, -inf in any field and +inf in gap_min or p_min.

    Kills: a validator that lets NaN through (isnan dropped: NaN compares false, so a
    guard would then pass everything), that takes 0 or a negative limit as "none", or
    that accepts +inf where it means "reject every state"."""
    params, g = PAPER_PLANT.as_array(), _gains(get_plant("beam_balance"), name)
    xa = _state(name, [0.3, 0.1, 0.6])
    base = [1e-6, 1e-6, 20.0, 0.0]
    for i in range(3):  # i_min (0 valid): test_limited_current.py
        bad = [math.nan, 0.0, -0.0, -1.0, 1e-310, -math.inf] + ([math.inf] if i < 2 else [])
        for v in bad:
            lim = list(base)
            lim[i] = v
            s, out = _limited(libp, name, xa, REF, params, g, lim)
            assert s == 2 and np.all(out == SENTINEL), (name, i, v, s, out)
            with pytest.raises(ValueError):  # refused by the binding, before the C
                limits_values(lim)
    lim = base[:2] + [math.inf, 0.0]  # +inf is "no voltage limit" (MAGLEV_NO_LIMIT)
    assert _limited(libp, name, xa, REF, params, g, lim)[0] == 0


def _sympy_u(name, xa, params, gains):
    """The controller's u from its SymPy law, evaluated by Python (no voltage limit)."""
    c = controllers()[name]
    plant = get_plant("beam_balance")
    law = c.derive(derive(plant))
    from maglev_sym.controllers import REF as REF_SYMS

    syms = (list(plant.state_symbols) + [z.symbol for z in c.states] + list(REF_SYMS[:4])
            + list(plant.params.symbols) + list(c.gains.symbols))
    fn = sp.lambdify([syms], law.u, "mpmath")
    return float(fn(list(xa) + list(REF) + list(params) + list(gains)))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_u_max_clips_the_voltage(libp, name):
    """u = clip(u_law, -u_max, u_max): exactly +-u_max below the law's |u|, the law's u
    above it.  Kills: a limited function that ignores u_max, clips to the wrong sign or
    to a fixed 20 V."""
    f32 = libp.precision == "float"
    params, g = PAPER_PLANT.as_array(), _gains(get_plant("beam_balance"), name)
    for x in ([0.3, 0.1, 0.6], [-0.7, 0.2, 1.1]):
        xa = _state(name, x)
        u = _sympy_u(name, xa, params, g)
        assert abs(u) > 1e-3, u
        for umax in (abs(u) / 2, abs(u) / 7, 2 * abs(u) + 1):
            s, out = _limited(libp, name, xa, REF, params, g, [1e-6, 1e-6, umax, 0.0])
            assert s == 0
            want = min(max(u, -umax), umax)
            if abs(u) > umax:
                assert out[-1] == np.copysign(np.float32(umax) if f32 else umax, u)
            else:
                assert out[-1] == pytest.approx(want, rel=2e-3 if f32 else 1e-9)
            if name in STATEFUL:  # the plain function with the same limit: the same bits
                s0, o0 = _plain(libp, name, xa, REF, params, g, umax)
                assert s0 == 0 and o0.tobytes() == out.tobytes()


# ------------------------------------------------------------------ Python bindings
class _Recorder:
    """A library stand-in: records calls (the binding must refuse before calling)."""

    def __init__(self):
        self.calls = []
        self.manifest = {"plant": "beam_balance"}
        self.functions = {f"{n}_limited": {} for n in CONTROLLERS}
        self.controller_ids = {n: i for i, n in enumerate(CONTROLLERS)}

    def call(self, *args):
        self.calls.append(args)
        return np.zeros(1)


@pytest.mark.parametrize("bad", [[math.nan, 1e-6, 1.0], [1e-6, 0.0, 1.0], [1e-6, 1e-6, -2.0],
                                 [1e-6, 1e-6], {"u_max": math.nan}, {"gap": 1.0}, "abc",
                                 [1e-6, 1e-6, "5"], [math.inf, 1e-6, 1.0], 3.0])
def test_binding_refuses_bad_limits_before_the_c(bad):
    """Kills a binding that passes unchecked limits to the C (the recorder sees a call)."""
    rec = _Recorder()
    with pytest.raises(ValueError):
        call_limited(rec, "nested", [0.3, 0.1, 0.6], REF, PAPER_PLANT, [1, 1, 1, 1], bad)
    assert rec.calls == []


def test_binding_matches_the_raw_call(lib):
    g = default_gains("nested", get_plant("beam_balance"))
    x = [0.3, 0.1, 0.6]
    u = lib.call("nested", x, REF, PAPER_PLANT.as_array(), g.as_array())
    assert call_limited(lib, "nested", x, REF, PAPER_PLANT, g).tobytes() == u.tobytes()
    L = limits_class()
    assert call_limited(lib, "nested", x, REF, PAPER_PLANT, g, L(u_max=1.0))[0] == 1.0
    assert call_limited(lib, "nested", x, REF, PAPER_PLANT, g, {"u_max": 1.0})[0] == 1.0
    with pytest.raises(MaglevStatusError) as err:  # the gap below gap_min: status 3
        call_limited(lib, "nested", x, REF, PAPER_PLANT, g, {"gap_min": 0.5})
    assert err.value.status == 3
    with pytest.raises(ValueError):
        call_limited(lib, "no_such_controller", x, REF, PAPER_PLANT, g)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_tick_binding_equals_the_time_function_at_exact_times(precision):
    """t = ticks * tick exact (tick = 0.25 s): the tick entry point is the reference at t.
    Kills a binding that passes the ticks as a float or the arguments in another order."""
    lib = load_library(precision=precision)
    refs = {"sine": [0.5, 0.1, 0.7], "bezier": [0.2, 0.6, 0.5, 2.5]}
    for ref, p in refs.items():
        for k in (0, 3, 6, 9):
            got = call_ticks(lib, ref, k, 0.25, p)
            want = lib.call(f"ref_{ref}", [k * 0.25], p)
            assert got.dtype == lib.dtype
            np.testing.assert_allclose(got, want, rtol=1e-6 if precision == "float" else 1e-14,
                                       atol=1e-7 if precision == "float" else 1e-15)


@pytest.mark.parametrize("ticks, tick, refp", [
    (-1, 1e-3, [0.5, 0.1, 0.7]), (2**32, 1e-3, [0.5, 0.1, 0.7]), (1.5, 1e-3, [0.5, 0.1, 0.7]),
    (True, 1e-3, [0.5, 0.1, 0.7]), ("3", 1e-3, [0.5, 0.1, 0.7]), (3, 0.0, [0.5, 0.1, 0.7]),
    (3, math.nan, [0.5, 0.1, 0.7]), (3, -1e-3, [0.5, 0.1, 0.7]), (3, 1e-3, [0.5, 0.1]),
    (3, 1e-3, [0.5, math.nan, 0.7])])
def test_tick_binding_refuses_bad_arguments(lib, ticks, tick, refp):
    with pytest.raises(ValueError):
        call_ticks(lib, "sine", ticks, tick, refp)


def test_tick_binding_largest_count_and_unknown_reference(lib):
    out = call_ticks(lib, "sine", 2**32 - 1, 1e-3, [0.5, 0.1, 0.7])
    assert np.all(np.isfinite(out))
    with pytest.raises(ValueError):
        call_ticks(lib, "nope", 1, 1e-3, [0.5, 0.1, 0.7])
