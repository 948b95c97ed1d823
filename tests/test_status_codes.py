"""Status codes of every function of every plant (docs/C_CONTRACT.md), at one valid point
from the declarations (``parity/base.py``) and its perturbations: the contract of
``contract.py`` is the generated function list; non-finite inputs (1), invalid parameters
(2, from each field's declared flags, the declared relations and hand-typed cases), the
gap (3), the current (4), the domain (5), overflow (6) and NULL (7); the C validators agree
with the Python checks of the declarations near every boundary.  Nothing is written on a
rejection.
"""

from __future__ import annotations

import ctypes
import math
import re
from pathlib import Path

import numpy as np
import pytest
from contract import DOMAIN, LOW_GAIN, NONFINITE, NULL, OK, OVERFLOW, PARAM, SINGULAR, contract, validated
from parity.base import base_args, nominal_state
from parity.draws import candidates, gap_roots, on_boundaries
from parity.formulas import formulas

from maglev_sym.codegen.functions import function_specs
from maglev_sym.codegen.kinds import arg_kinds
from maglev_sym.plants import plants
from maglev_sym.runtime.bindings import load_library

GENERATED = Path(__file__).resolve().parents[1] / "generated"
SENTINEL = -123456.789
PLANTS = list(plants().values())
CASES = [(p.name, f) for p in PLANTS for f in contract(p)]
IDS = [f"{plants()[p].prefix}{f}" for p, f in CASES]
#: hand-typed validity cases (the rules as the docs state them), for the vectors that
#: have them: (values, status)
HAND = {
    "nested": [((1.0, 2.9, 1.5, 1.0), PARAM), ((0.5, 3.0, 1.5, 1.0), PARAM),  # alpha K < 2 beta
               ((1.0, 3.0 * (1 - 1e-9), 1.5, 1.0), PARAM), ((1.0, 3.0, 1.5, 1.0), OK),
               ((0.5, 6.0, 1.5, 1.0), OK), ((0.3, 2 * 0.7 / 0.3, 0.7, 1.0), OK)],
    "linearizing": [((9.0, 3.0, 3.0), PARAM), ((9.0 * (1 - 1e-12), 3.0, 3.0), OK),  # Routh
                    ((1.0, 3.0, 3.0), OK)],
    "nested_integral": [((1.0, 2.4, 1.2, 0.5, 5.5), PARAM), ((1.0, 3.0, 1.2, 0.6, 5.5), PARAM),
                        ((1.0, 2.41, 1.2, 0.59, 5.5), OK)],  # strict alpha K > 2 beta > 4 gamma
    "bezier": [((-0.1, 0.4, 0.0, 0.0), PARAM), ((-0.1, 0.4, 7.0, 0.0), PARAM),
               ((-0.1, 0.4, 1.0, 1.0 - 1e-12), PARAM)],  # t_f > t_i
    "sine": [((0.4, 0.0, 0.0), OK), ((0.0, -1.0, -3.0), OK)],  # any finite sine
}
BAD_POSITIVE = (0.0, -0.0, -1.0, -1e-300, 1e-310, 5e-324)  # subnormals too
BAD_INFINITE = (math.nan, -math.nan, -math.inf)  # +inf is "no limit"
BAD_NONNEGATIVE = (-1.0, -1e-300, 1e-310, math.nan, math.inf)


@pytest.fixture(scope="module")
def libs():
    return {p.name: load_library(plant=p) for p in PLANTS}


def _keys(plant, name):
    return contract(plants()[plant])[name][0]


def _base(plant, name):
    return base_args(plants()[plant], _keys(plant, name))


def _status(lib, name, args):
    s, out = lib.call_status(name, *args, fill=SENTINEL)
    if s != OK:
        assert np.all(out == SENTINEL), f"{name} wrote {out} with status {s}"
    return s


def _with(args, i, j, value):
    new = [np.array(a, dtype=float) for a in args]
    new[i][j] = value
    return new


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_contract_is_the_generated_function_list(libs, plant):
    """The specs, the manifest order, the argument kinds, the checks and the header's
    documented errors are the contract's (kills a function, check or validator dropped
    from the generator, or a family generated in another order)."""
    pl = plants()[plant]
    want = contract(pl)
    specs = function_specs(pl)
    assert [s.name for s in specs] == list(want)
    assert [f["name"] for f in libs[plant].manifest["functions"]] == [pl.prefix + n for n in want]
    header = (GENERATED / f"{pl.file_stem}.h").read_text()
    for s in specs:
        keys, checks = want[s.name]
        assert tuple(s.args) == keys, s.name
        assert tuple(dict.fromkeys(c.split(":")[0] for c in s.checks)) == checks, s.name
        doc = re.search(rf"Errors: ([^.]*)\. \*/\nint {pl.prefix}{s.name}\(", header).group(1)
        err = f"{pl.macro_prefix}ERR_"
        assert (f"{err}SINGULAR" in doc) == ("gap" in checks), s.name
        assert (f"{err}LOW_GAIN" in doc) == bool({"low_gain", "min_current"} & set(checks))
        assert (f"{err}DOMAIN" in doc) == ("domain" in checks), s.name
        assert (f"{err}PARAM" in doc) == any(validated(k) for k in keys), s.name


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_base_point_is_accepted(libs, plant, name):
    s, out = libs[plant].call_status(name, *_base(plant, name), fill=SENTINEL)
    assert s == OK and np.all(np.isfinite(out)) and not np.any(out == SENTINEL)


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_nonfinite_input_returns_1_and_writes_nothing(libs, plant, name):
    args, kinds = _base(plant, name), arg_kinds(plants()[plant])
    for i, key in enumerate(_keys(plant, name)):
        vec = kinds[key].vector
        if vec is not None and not vec.finite_required:  # +inf: none, NaN: ERR_PARAM
            continue
        for j in range(len(args[i])):
            for bad in (math.nan, math.inf, -math.inf):
                assert _status(libs[plant], name, _with(args, i, j, bad)) == NONFINITE, (i, j)


def _field_cases(vec):
    """(field, value, status) from each field's declared flags."""
    for j, f in enumerate(vec.fields):
        if f.positive:
            yield from ((j, v, PARAM) for v in BAD_POSITIVE)
        if f.nonnegative:
            yield from ((j, v, PARAM) for v in BAD_NONNEGATIVE)
            yield j, 0.0, OK  # 0: no bound
        if f.infinite:
            yield from ((j, v, PARAM) for v in BAD_INFINITE)
            yield j, math.inf, OK
        elif not vec.finite_required and not f.nonnegative:  # checked by the validator
            yield from ((j, v, PARAM) for v in (math.nan, math.inf, -math.inf))


def _relation_cases(vec, point, rng):
    """Rows: the base point moved onto each declared relation's boundary (a strict one is
    invalid there, kills > -> >=), and a relative 1e-6 to either side of it."""
    rows = np.tile(point, (8, 1))
    return np.vstack([on_boundaries(vec, rows, rng, side, nudge) for side, nudge in
                      (("inside", 0.0), ("inside", 1e-6), ("outside", 1e-6))])


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_invalid_parameter_returns_2_and_writes_nothing(libs, plant, name, rng):
    pl, lib = plants()[plant], libs[plant]
    args, kinds = _base(plant, name), arg_kinds(pl)
    checked = 0
    for i, key in enumerate(_keys(plant, name)):
        if not validated(key):
            continue
        vec = kinds[key].vector
        for j, v, want in _field_cases(vec):
            assert _status(lib, name, _with(args, i, j, v)) == want, (key, j, v)
            checked += 1
        rows = _relation_cases(vec, args[i], rng)
        for row, ok in zip(rows, vec.admissible(rows)):  # the declared relation, lambdified
            assert _status(lib, name, args[:i] + [row] + args[i + 1:]) == (OK if ok else PARAM)
            checked += 1
        for values, want in HAND.get(vec.name, ()):
            assert _status(lib, name, args[:i] + [np.array(values)] + args[i + 1:]) == want
            checked += 1
        if key in ("plant", "plant_ctrl"):
            for j, v in formulas(pl).invalid_plants:
                assert _status(lib, name, _with(args, i, j, v)) == PARAM, (j, v)
                checked += 1
    assert checked > 0 or not any(validated(k) for k in _keys(plant, name))


VALIDATED = [(p.name, k) for p in PLANTS for k in dict.fromkeys(
    k for f in contract(p) for k in contract(p)[f][0]) if validated(k)]


@pytest.mark.parametrize("plant,key", VALIDATED, ids=[f"{plants()[p].prefix}{k}" for p, k in VALIDATED])
def test_c_validator_agrees_with_the_declared_checks(libs, plant, key, rng):
    """C status 2 exactly where the declaration's Python check (the dataclasses') raises:
    random rows around the defaults, signs flipped, every declared relation straddled by a
    relative 1e-11, fields at 1e+-300 (the derived constants' overflow and underflow)."""
    pl = plants()[plant]
    name = next(f for f in contract(pl) if key in _keys(plant, f))
    i = _keys(plant, name).index(key)
    args = _base(plant, name)
    vec = arg_kinds(pl)[key].vector
    n = 3000
    v = candidates(vec, args[i], rng, n, 0.7)
    v = np.where(rng.random(v.shape) < 0.03, -v, v)
    v[: n // 3] = on_boundaries(vec, v[: n // 3], rng, "inside", 1e-11)
    v[n // 3: 2 * n // 3] = on_boundaries(vec, v[n // 3: 2 * n // 3], rng, "outside", 1e-11)
    extreme = rng.random(v.shape) < 0.02
    v[extreme] = np.copysign(rng.choice([1e300, 1e-300], extreme.sum()), v[extreme])
    batch = [np.tile(a, (n, 1)) for a in args]
    batch[i] = v
    _, st = libs[plant].batch(name, *batch, check=False)
    py_ok = np.array([_passes(vec, row) for row in v])
    assert 0 < py_ok.sum() < n
    assert np.array_equal(st == PARAM, ~py_ok), np.flatnonzero((st == PARAM) == py_ok)[:5]


def _passes(vec, row) -> bool:
    try:
        vec.check([float(a) for a in row])
    except ValueError:
        return False
    return True


GAP = [(p, f) for p, f in CASES if "gap" in contract(plants()[p])[f][1]]


@pytest.mark.parametrize("plant,name", GAP, ids=[f"{plants()[p].prefix}{f}" for p, f in GAP])
def test_zero_air_gap_returns_3(libs, plant, name):
    """At the roots of the declared gap, below the threshold: 3; just above it: not 3."""
    pl = plants()[plant]
    args, thr = _base(plant, name), formulas(pl).gap_min
    roots = gap_roots(pl)
    x1s = [sgn * r(s) for r in roots for sgn in (1.0, -1.0) for s in (0.0, 0.5 * thr, 0.999 * thr)]
    for x1 in x1s + [-0.0]:
        assert _status(libs[plant], name, _with(args, 0, 0, x1)) == SINGULAR, x1
    assert _status(libs[plant], name, _with(args, 0, 0, float(roots[0](2 * thr)))) != SINGULAR


LOW = [(p, f) for p, f in CASES if "low_gain" in contract(plants()[p])[f][1]]


@pytest.mark.parametrize("plant,name", LOW, ids=[f"{plants()[p].prefix}{f}" for p, f in LOW])
def test_zero_current_returns_4(libs, plant, name):
    """Zero current, and |p| (by hand) just below P_MIN: 4; just above it: not 4."""
    pl = plants()[plant]
    args = _base(plant, name)
    keys = _keys(plant, name)
    model = args[keys.index("plant_ctrl" if "plant_ctrl" in keys else "plant")]
    unit = args[0][: pl.n].copy()
    unit[-1] = 1.0
    form = formulas(pl)
    i_star = form.p_min / abs(form.p(unit[None], model[None])[0])
    for x_n, low in ((0.0, True), (-0.0, True), (1e-3 * i_star, True), (-0.99 * i_star, True),
                     (0.99 * i_star, True), (1.01 * i_star, False), (-1.01 * i_star, False)):
        st = _status(libs[plant], name, _with(args, 0, pl.n - 1, x_n))
        assert (st == LOW_GAIN) == low, (x_n, st)


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_zero_current_is_a_valid_state_for_the_plant_functions(libs, plant):
    n = plants()[plant].n
    for name in ("plant_rhs", "flat_map", "h_p"):
        s, out = libs[plant].call_status(name, *_with(_base(plant, name), 0, n - 1, 0.0))
        assert s == OK
        if name == "h_p":
            assert out[1] == 0.0  # p is proportional to the current: exactly 0


def _reflected(plant, x):
    """F of x with its magnetic term reflected: no real current (radicand < 0)."""
    form, P = formulas(plant), plant.params.defaults[None]
    z = x.copy()
    z[:, -1] = 0.0
    F = form.flat(x, P)
    F[:, -1] = 2 * form.flat(z, P)[:, -1] - F[:, -1]
    return F, form.flat(z, P)[:, -1]


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_flat_inverse_outside_the_domain_returns_5(libs, plant):
    pl = plants()[plant]
    x = np.tile(nominal_state(pl), (12, 1))
    x[:, 0] *= np.repeat([0.5, 1.0, -1.5, 2.5], 3)
    x[:, -1] *= np.tile([1e-4, 1.0, 3.0], 4)
    P = pl.params.defaults
    for F in _reflected(pl, x)[0]:
        assert _status(libs[plant], "flat_inverse", [F, P]) == DOMAIN, F


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_flat_inverse_at_the_zero_current_boundary_is_not_an_overflow(libs, plant):
    """Regression (found on the beam): the domain check used to test a differently rounded
    radicand than the root takes; at the zero-current boundary the two disagreed and the
    function reported an overflow (NaN).  Exact boundary and +-6 ulps: 0 or 5, never 6.
    The beam's input that used to fail: F = [0.4, 0.0, -4.879228509630884] (Section 4)."""
    pl = plants()[plant]
    x = np.tile(nominal_state(pl), (5, 1))
    x[:, 0] *= [1.0, -1.0, 1.75, 0.25, 2.5]
    _, at_zero = _reflected(pl, x)
    for F1, Fn in zip(x[:, 0], at_zero):
        for k in range(-6, 7):
            F = np.r_[F1, np.zeros(pl.n - 2), Fn + k * np.spacing(Fn)]
            s, out = libs[plant].call_status("flat_inverse", F, pl.params.defaults, fill=SENTINEL)
            assert s in (OK, DOMAIN), f"F = {F.tolist()} -> status {s}"
            if s == OK:
                assert 0.0 <= out[-1] < 1e-6 * abs(nominal_state(pl)[-1])


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_overflow_returns_6_and_writes_nothing(libs, plant):
    lib = libs[plant]
    for name in ("plant_rhs", "flat_map", "h_p"):
        args = _base(plant, name)
        assert _status(lib, name, _with(args, 0, plants()[plant].n - 1, 1e200)) == OVERFLOW, name
    tiny_T = np.array([-0.1, 0.4, 0.0, 1e-300])
    assert _status(lib, "ref_bezier", [np.array([0.5e-300]), tiny_T]) == OVERFLOW


_dptr = ctypes.POINTER(ctypes.c_double)


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_null_pointer_returns_7(libs, plant, name):
    lib = libs[plant]
    arrays = [np.ascontiguousarray(a, dtype=float) for a in _base(plant, name)]
    out = np.full(lib.n_out(name), SENTINEL)
    ptrs = [a.ctypes.data_as(_dptr) for a in arrays] + [out.ctypes.data_as(_dptr)]
    fn = getattr(lib.raw, f"{plants()[plant].prefix}{name}")
    assert fn(*ptrs) == OK
    out[:] = SENTINEL
    for k in range(len(ptrs)):
        args = list(ptrs)
        args[k] = None
        assert fn(*args) == NULL, k
        assert np.all(out == SENTINEL)
    # batch: a NULL input gives status 7 for every point; a NULL status array gives -1
    bfn = getattr(lib.raw, f"{plants()[plant].prefix}{name}_batch")
    status = np.zeros(3, dtype=np.intc)
    sptr = status.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
    assert bfn(3, None, *ptrs[1:-1], None, sptr) == 3
    assert np.all(status == NULL)
    assert bfn(1, *ptrs, None) == -1
