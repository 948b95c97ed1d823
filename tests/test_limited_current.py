"""The minimum current ``limits.i_min`` [A] of the ``*_limited`` entry points.

``limits = (gap_min, p_min, u_max, i_min)``: |x_n| < i_min (x_n the coil current, x3 of
both plants) is ``ERR_LOW_GAIN`` (4), checked after the gap (3) and with the input
gain; ``i_min = 0`` (the default) is no bound; NaN, negative, subnormal (of the
precision) and infinite values are ``ERR_PARAM`` (2) with nothing written.  The
reference statuses are computed here in Python from the gap and p typed in from the
plants' equations (beam: |sin x1| and 2 alpha1 x3 / (L sin^2 x1); ball: |x1| and
2 C x3 / (m L x1^2)), in the library's precision; the plain function (whose own tests
pin it) is the bitwise reference of the accepted outputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from maglev_sym.controllers import controllers, default_gains
from maglev_sym.plants import get_plant
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.limits import call_limited, limits_class, limits_values

CONTROLLERS = list(controllers())
PLANTS = ["beam_balance", "levitated_ball"]
PRECISIONS = ["double", "float"]
SENTINEL = 12345.0
#: (gap_min, p_min, u_max) of these tests: the default thresholds, no voltage limit
BASE = [1e-6, 1e-6, math.inf]
#: the index of i_min in the C vector (appended: indices 0-2 keep their meaning)
I_MIN = 3


@pytest.fixture(scope="module", params=[(p, q) for p in PLANTS for q in PRECISIONS],
                ids=lambda pq: f"{pq[0]}-{pq[1]}")
def env(request):
    plant_name, precision = request.param
    plant = get_plant(plant_name)
    lib = load_library(precision=precision, plant=plant_name)
    x0 = np.array([f.default for f in plant.state])
    ref = list(load_library(plant=plant_name).call("flat_map", x0, plant.params.defaults))
    return plant, lib, np.dtype(lib.dtype).type, x0, ref + [0.0]


def _xa(name, x):
    return list(x) + [0.01] * len(controllers()[name].states)


def _gap_and_p(plant_name, x, params):
    """|gap| and |p| of the plant's equations at x (typed in, not derived)."""
    if plant_name == "beam_balance":
        Ce, J, l, _, _, _, L, _ = params
        s = math.sin(x[0])
        return abs(s), abs(2 * Ce / (J * l * l) * x[2] / (L * s * s))
    m, _, C, L, _ = params
    return abs(x[0]), abs(2 * C * x[2] / (m * L * x[0] ** 2))


def reference_status(plant_name, x, limits, params, t) -> int:
    """The documented status order in the library's precision ``t``: the limits are valid
    here; the gap (3) first, then |x3| < i_min or |p| < p_min (4), else 0."""
    gap, p = _gap_and_p(plant_name, [float(t(v)) for v in x], params)
    gap_min, p_min, _, i_min = (t(v) for v in limits)
    if not gap >= gap_min:
        return 3
    if not abs(t(x[2])) >= i_min or not p >= p_min:
        return 4
    return 0


def _states(x0, t):
    """The nominal state and a second one, each with both signs of the current, rounded
    to the precision (the C sees these values exactly)."""
    xs = [x0, x0 * np.array([1.2, 1.0, 0.7]) + np.array([0.0, 0.05, 0.0])]
    return [np.array([float(t(v)) for v in x * [1, 1, s]]) for x in xs for s in (1, -1)]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_i_min_boundaries_match_the_python_reference(env, name):
    """i_min one ulp below |x3|, at |x3|, one ulp above (in the precision), both signs of
    the current: C status == reference (0, 0, 4); accepted outputs bitwise those of the
    default limits, rejected ones untouched; i_min and gap_min both violated: 3.

    Kills: ``>`` for ``>=`` (at |x3|: 4 instead of 0), a guard without fabs (the negative
    current: 4 below), a guard reading x1 or x2 or limits[1] instead of x3 and limits[3],
    the current checked before the gap (the combined case: 4), a guard that writes or
    alters the outputs."""
    plant, lib, t, x0, ref = env
    params = plant.params.defaults
    g = default_gains(name, plant).as_array()
    for x in _states(x0, t):
        xa = _xa(name, x)
        s0, o0 = lib.call_status(f"{name}_limited", xa, ref, params, g, BASE + [0.0],
                                 fill=SENTINEL)
        assert s0 == 0, (name, x, s0)
        c = abs(t(x[2]))
        gap, p = _gap_and_p(plant.name, x, params)
        assert p >= 1e3 * BASE[1]  # the gain check alone accepts: a 4 below is the current's
        for i_min, want in ((np.nextafter(c, t(0)), 0), (c, 0), (np.nextafter(c, t(np.inf)), 4)):
            lim = BASE + [float(i_min)]
            assert reference_status(plant.name, x, lim, params, t) == want
            s, out = lib.call_status(f"{name}_limited", xa, ref, params, g, lim, fill=SENTINEL)
            assert s == want, (name, x, float(i_min), s)
            if s == 0:
                assert out.tobytes() == o0.tobytes()
            else:
                assert np.all(out == SENTINEL)
        both = [2 * gap, BASE[1], BASE[2], 2 * float(c)]
        assert reference_status(plant.name, x, both, params, t) == 3
        assert lib.call_status(f"{name}_limited", xa, ref, params, g, both,
                               fill=SENTINEL)[0] == 3


#: i_min values the C must refuse in both precisions (and the binding, in double)
BAD = [math.nan, -1.0, -1e-30, -1.1754943508222875e-38, math.inf, -math.inf]  # -FLT_MIN
#: subnormal in the precision (1e-40 is a normal double: the float validator must use
#: FLT_MIN, not DBL_MIN)
SUBNORMAL = {"double": [1e-310, 5e-324], "float": [1e-40, 1.4e-45]}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_bad_i_min_is_status_2_and_writes_nothing(env, name):
    """NaN, negative, +-inf and subnormal i_min: status 2, outputs untouched; 0 and -0
    (no bound): status 0 with the default bits.

    Kills: a validator without the i_min term (a NaN i_min then compares false and the
    guard rejects every state: 4; a negative one passes every state: 0), a positivity
    rule for i_min (0 = "none" would be status 2), a float validator testing DBL_MIN,
    an infinite i_min accepted."""
    plant, lib, t, x0, ref = env
    params = plant.params.defaults
    g = default_gains(name, plant).as_array()
    xa = _xa(name, _states(x0, t)[0])
    s0, o0 = lib.call_status(f"{name}_limited", xa, ref, params, g, BASE + [0.0], fill=SENTINEL)
    assert s0 == 0
    for v in BAD + SUBNORMAL[lib.precision]:
        s, out = lib.call_status(f"{name}_limited", xa, ref, params, g, BASE + [v],
                                 fill=SENTINEL)
        assert s == 2 and np.all(out == SENTINEL), (name, v, s, out)
    for v in (0.0, -0.0):
        s, out = lib.call_status(f"{name}_limited", xa, ref, params, g, BASE + [v],
                                 fill=SENTINEL)
        assert s == 0 and out.tobytes() == o0.tobytes(), (name, v)


@pytest.mark.parametrize("v", BAD + SUBNORMAL["double"])
def test_binding_names_the_bad_i_min(v):
    """The binding refuses what the double validator refuses, naming i_min and why.
    Kills a binding (or declaration) without the i_min rule: no ValueError."""
    for limits in (BASE + [v], {"i_min": v}):
        with pytest.raises(ValueError, match="i_min"):
            limits_values(limits)
    with pytest.raises(ValueError, match="i_min"):
        limits_class()(i_min=v)


def test_three_sequence_means_i_min_zero(lib):
    """``(gap_min, p_min, u_max)``, the form from before i_min, is i_min = 0: the same
    C vector and the same bits as the 4-sequence with 0, where an i_min above |x3| would
    give status 4.  Kills a binding that pads with another value (a default threshold:
    4 at a small current), at another position, or refuses the 3-sequence; a 2- or
    5-sequence is still refused."""
    plant = get_plant("beam_balance")
    g = default_gains("nested", plant)
    x, ref, umax = [0.4, 0.1, 5e-7], [0.4, 0.1, -0.0097, 0.0], 50.0
    three = [1e-6, 1e-12, umax]
    assert limits_values(three).tolist() == three + [0.0]
    got = call_limited(lib, "nested", x, ref, plant.params.defaults, g, three)
    want = call_limited(lib, "nested", x, ref, plant.params.defaults, g, three + [0.0])
    assert got.tobytes() == want.tobytes()
    s = lib.call_status("nested_limited", x, ref, plant.params.defaults, g.as_array(),
                        three + [2e-6], fill=SENTINEL)[0]
    assert s == 4  # the same point with a current bound above |x3| = 5e-7
    for bad in (three[:2], three + [0.0, 1.0]):
        with pytest.raises(ValueError):
            limits_values(bad)


def test_the_declaration_generates_the_layout_and_defaults():
    """MAGLEV_NLIMITS, DEFAULT_limits, the manifest and the dataclass follow the one
    declaration: i_min last, unit the current's (A), default 0.  Kills a hand-typed
    layout that was not extended (3 fields) or a unit not taken from the plant."""
    import json
    from pathlib import Path

    gen = Path(__file__).resolve().parents[1] / "generated"
    for plant_name, stem, man in (("beam_balance", "maglev", "manifest.json"),
                                  ("levitated_ball", "ball", "manifest_levitated_ball.json")):
        plant = get_plant(plant_name)
        fields = json.loads((gen / man).read_text())["vectors"]["limits"]["fields"]
        assert [f["name"] for f in fields][I_MIN] == "i_min" and len(fields) == 4
        assert fields[I_MIN]["unit"] == plant.state[plant.current_index].unit == "A"
        assert fields[I_MIN]["default"] == 0.0
        header = (gen / f"{stem}.h").read_text()
        mp = plant.macro_prefix
        assert f"#define {mp}NLIMITS 4\n" in header
        assert f"#define {mp}DEFAULT_limits {{" in header
        line = header.split(f"#define {mp}DEFAULT_limits {{")[1].split("}")[0]
        assert len(line.split(",")) == 4 and line.split(",")[-1].strip() == "0.0"
        assert limits_class(plant)().i_min == 0.0
