"""The generated C library: parity with the derivation, status codes, build hygiene,
determinism of the generator.

Parity compares every public function, through its ``*_batch`` entry point, with
its SymPy expression (``function_specs()``) lambdified with NumPy, at >= 10,000
accepted random admissible points per function, including points near the
saturation corners of (16), near sigma = 0 for (33) and close to (but off) the
singular set.  The relative error is defined in ``tolerances.py``.
"""

from __future__ import annotations

import ctypes
import difflib
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from sampling import (
    PAPER_PLANT,
    alpha1,
    alpha2,
    corner_q,
    e_from_q,
    flat_F,
    near_singular_states,
    nested_gains,
    plants,
    reference_for_errors,
    signed,
    sliding_gains,
    stage_inputs,
    states,
)
from tolerances import P_MIN, PARITY_RTOL, SIN_MIN, assert_close, relative_error, rounding_scale

from maglev_sym import controllers
from maglev_sym.codegen import render_all, write_files
from maglev_sym.codegen.function_spec import FunctionSpec
from maglev_sym.codegen.functions import function_specs
from maglev_sym.codegen.kinds import limits_vector
from maglev_sym.codegen.sympy_to_casadi import UndeclaredSymbolError, build_casadi_function, to_casadi
from maglev_sym.paper import names
from maglev_sym.plants import get_plant
from maglev_sym.runtime.bindings import MaglevStatusError
from maglev_sym.runtime.build import STRICT_FLAGS, compile_check

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
MANIFEST = json.loads((GENERATED / "manifest.json").read_text())
#: every generated C source and header (the double API maglev.c/.h and any variant)
C_SOURCES = sorted(GENERATED.glob("*.c"))
C_HEADERS = sorted(GENERATED.glob("*.h"))
FUNCTIONS = [f["name"][len("maglev_"):] for f in MANIFEST["functions"]]
SENTINEL = -123456.789

OK, NONFINITE, PARAM, SINGULAR, LOW_GAIN, DOMAIN, OVERFLOW, NULL = range(8)

#: the API contract, stated here independently of spec.py: which domain checks each
#: function makes after the universal NULL / non-finite / parameter checks
RULES = {
    "plant_rhs": ("gap",), "flat_map": ("gap",), "flat_inverse": ("gap", "domain"),
    "h_p": ("gap",), "ref_bezier": (), "ref_sine": (),
    "nested": ("gap", "low_gain"), "sliding": ("gap", "low_gain"),
    "nested_lyapunov": ("gap", "low_gain"), "sliding_surface": ("gap", "low_gain"),
    "stage_nested": ("gap", "low_gain"), "stage_sliding": ("gap", "low_gain"),
    # the baseline controllers (docs/CONTROLLERS.md); lqr has no domain check: a reference
    # without a real current (x* = F^-1(y*...) undefined) is reported as an overflow
    "linearizing": ("gap", "low_gain"), "lqr": ("gap", "low_gain"),
    "sliding_bl": ("gap", "low_gain"), "linearizing_lyapunov": ("gap", "low_gain"),
    "lqr_deviation": ("gap", "low_gain"), "sliding_bl_surface": ("gap", "low_gain"),
    "stage_linearizing": ("gap", "low_gain"), "stage_lqr": ("gap", "low_gain"),
    "stage_sliding_bl": ("gap", "low_gain"),
    # integral action (docs/NESTED_INTEGRAL.md): the state argument is (x, z)
    "nested_integral": ("gap", "low_gain"), "nested_integral_lyapunov": ("gap", "low_gain"),
    "stage_nested_integral": ("gap", "low_gain"),
    # super-twisting (docs/SUPER_TWISTING.md): the state argument is (x, z)
    "super_twisting": ("gap", "low_gain"), "super_twisting_surface": ("gap", "low_gain"),
    "stage_super_twisting": ("gap", "low_gain"),
    # runtime limits (docs/C_CONTRACT.md): the checks against limits.gap_min, then
    # limits.i_min (|current|) and p_min
    **{f"{n}_limited": ("gap", "min_current", "low_gain") for n in (
        "nested", "sliding", "linearizing", "lqr", "sliding_bl", "nested_integral",
        "super_twisting")},
}
#: which validity rule applies to each input of each function (None: none)
VALIDITY = {
    "plant_rhs": (None, None, "plant"), "flat_map": (None, "plant"),
    "flat_inverse": (None, "plant"), "h_p": (None, "plant"),
    "ref_bezier": (None, "bezier"), "ref_sine": (None, None),
    "nested": (None, None, "plant", "nested"), "sliding": (None, None, "plant", "sliding"),
    "nested_lyapunov": (None, None, "plant", "nested"),
    "sliding_surface": (None, None, "plant", "sliding"),
    "stage_nested": (None, None, "plant", "plant", "nested", "umax"),
    "stage_sliding": (None, None, "plant", "plant", "sliding", "umax"),
    # linearizing: positive and Routh (k2 k3 > k1); sliding_bl: positive; lqr: any finite
    "linearizing": (None, None, "plant", "linearizing"), "lqr": (None, None, "plant", None),
    "sliding_bl": (None, None, "plant", "sliding"),
    "linearizing_lyapunov": (None, None, "plant", "linearizing"),
    "lqr_deviation": (None, None, "plant", None),
    "sliding_bl_surface": (None, None, "plant", "sliding"),
    "stage_linearizing": (None, None, "plant", "plant", "linearizing", "umax"),
    "stage_lqr": (None, None, "plant", "plant", None, "umax"),
    "stage_sliding_bl": (None, None, "plant", "plant", "sliding", "umax"),
    "nested_integral": (None, None, "plant", "nested_integral", "umax"),
    "nested_integral_lyapunov": (None, None, "plant", "nested_integral"),
    "stage_nested_integral": (None, None, "plant", "plant", "nested_integral", "umax"),
    # super_twisting: every gain positive (the "sliding" rule)
    "super_twisting": (None, None, "plant", "sliding", "umax"),
    "super_twisting_surface": (None, None, "plant", "sliding"),
    "stage_super_twisting": (None, None, "plant", "plant", "sliding", "umax"),
    "nested_limited": (None, None, "plant", "nested", "limits"),
    "sliding_limited": (None, None, "plant", "sliding", "limits"),
    "linearizing_limited": (None, None, "plant", "linearizing", "limits"),
    "lqr_limited": (None, None, "plant", None, "limits"),
    "sliding_bl_limited": (None, None, "plant", "sliding", "limits"),
    "nested_integral_limited": (None, None, "plant", "nested_integral", "limits"),
    "super_twisting_limited": (None, None, "plant", "sliding", "limits"),
}


def test_manifest_lists_the_expected_functions(specs):
    """The manifest, the specs, the header's documented errors and RULES agree."""
    assert FUNCTIONS == list(specs)
    assert sorted(RULES) == sorted(FUNCTIONS) == sorted(VALIDITY) == sorted(BASE)
    header = (GENERATED / "maglev.h").read_text()
    for name, rules in RULES.items():
        checks = specs[name].checks
        spec_rules = tuple(dict.fromkeys("gap" if c.startswith("gap:") else c for c in checks))
        assert spec_rules == rules, name
        doc = re.search(rf"Errors: ([^.]*)\. \*/\nint maglev_{name}\(", header).group(1)
        assert ("MAGLEV_ERR_SINGULAR" in doc) == ("gap" in rules), name
        assert ("MAGLEV_ERR_LOW_GAIN" in doc) == ("low_gain" in rules), name
        assert ("MAGLEV_ERR_DOMAIN" in doc) == ("domain" in rules), name
        assert ("MAGLEV_ERR_PARAM" in doc) == any(VALIDITY[name]), name


# =========================================================================== parity
def _mixed_states(rng, n_main, n_near, n_singular):
    """Regular states, states near the singular set, and states on it (rejected, 3)."""
    x = [states(rng, n_main), near_singular_states(rng, n_near)]
    xs = states(rng, n_singular)
    xs[:, 0] = rng.choice([0.0, -0.0, np.pi, -np.pi, 2 * np.pi], n_singular) + signed(
        rng, n_singular, 0.0, 0.9 * SIN_MIN) * rng.integers(0, 2, n_singular)
    x.append(xs)
    return np.concatenate(x)


def _inputs_state_only(name):
    def make(rng):
        x = _mixed_states(rng, 8500, 2000, 400)
        n = len(x)
        x[:300, 2] = 0.0  # zero current is a valid state of the plant
        plant = plants(rng, n)
        if name == "plant_rhs":
            return [x, rng.uniform(-50, 50, (n, 1)), plant]
        return [x, plant]
    return make


def _inputs_flat_inverse(rng):
    n_ok, n_bad = 10500, 500
    n = n_ok + n_bad
    F1 = _mixed_states(rng, 8900, 2000, 100)[:, 0]
    rng.shuffle(F1)
    plant = plants(rng, n)
    a2 = alpha2(plant)
    # magnetic term W = F3 + alpha2 cos F1 from 1e-9 alpha2 (near the zero-current edge,
    # but far above the rounding of the sum) to 1e3 alpha2; the last ones negative (5)
    W = a2 * 10.0 ** rng.uniform(-9, 3, n)
    W[n_ok:] *= -1
    return [np.column_stack([F1, rng.uniform(-3, 3, n), W - a2 * np.cos(F1)]), plant]


def _inputs_ref_bezier(rng):
    n_ok, n_bad = 10500, 400
    n = n_ok + n_bad
    ti = rng.uniform(-10, 10, n)
    T = 10.0 ** rng.uniform(-1, 1.5, n)
    tau = rng.uniform(-0.5, 1.5, n)
    tau[:1000] = rng.choice([0.0, 1.0], 1000) + signed(rng, 1000, 0, 1e-6)  # the knots
    t = ti + T * tau
    t[1000:1200] = ti[1000:1200]
    t[1200:1400] = (ti + T)[1200:1400]
    tf = ti + T
    tf[n_ok:] = ti[n_ok:] - rng.uniform(0, 5, n_bad) * rng.integers(0, 2, n_bad)  # t_f <= t_i
    p = np.column_stack([rng.uniform(-1.4, 1.4, n), rng.uniform(-1.4, 1.4, n), ti, tf])
    return [t[:, None], p]


def _inputs_ref_sine(rng):
    n = 10500
    p = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n),
                         rng.uniform(-10, 10, n)])
    return [rng.uniform(-50, 50, (n, 1)), p]


def _controller_states(rng):
    """8500 regular states, 1000 low-current states (|x3| down to 1e-9 A: some below the
    p threshold, status 4), 1800 near-singular and 300 singular (status 3) states."""
    x = _mixed_states(rng, 8500, 1800, 300)
    low = states(rng, 1000)
    low[:, 2] = signed(rng, 1000, 1e-9, 1e-4)
    return np.concatenate([x[:8500], low, x[8500:]])


def _reference(x, plant, e, rng):
    """r = F(x) - e; on the singular set (F undefined) a finite reference near x instead,
    so that those points test the gap check (3), not the non-finite check (1)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ref = reference_for_errors(x, plant, e, rng.uniform(-20, 20, len(x)))
    bad = ~np.all(np.isfinite(ref), axis=1)
    ref[bad, :3] = x[bad] - e[bad]
    return ref


def _inputs_nested(rng):
    x = _controller_states(rng)
    n = len(x)
    plant = plants(rng, n)
    gains = nested_gains(rng, n)
    q = rng.uniform(-5, 5, (n, 3)) * 10.0 ** rng.uniform(-3, 1, (n, 1))
    q[:3500] = corner_q(rng, 3500, gains[:3500])  # corners of the saturations of (16)
    e = e_from_q(q, gains[:, 3])
    return [x, _reference(x, plant, e, rng), plant, gains]


def _inputs_sliding(rng):
    x = _controller_states(rng)
    n = len(x)
    plant = plants(rng, n)
    gains = sliding_gains(rng, n)
    W, lam1, lam2 = gains.T
    e = rng.uniform(-1, 1, (n, 3)) * 10.0 ** rng.uniform(-3, 1, (n, 1))
    # sigma = e3 + lambda2 e2 + lambda1 e1 tiny but nonzero on the first 3500 points:
    # |sigma| >= 1e-7 (1 + lambda1 + lambda2) is >= 1e6 times its rounding error
    k = 3500
    sigma = signed(rng, k, 1e-7, 1e-5) * (1 + lam1[:k] + lam2[:k])
    e[:k, 2] = sigma - lam2[:k] * e[:k, 1] - lam1[:k] * e[:k, 0]
    return [x, _reference(x, plant, e, rng), plant, gains]


INPUTS = {
    "plant_rhs": _inputs_state_only("plant_rhs"),
    "flat_map": _inputs_state_only("flat_map"),
    "h_p": _inputs_state_only("h_p"),
    "flat_inverse": _inputs_flat_inverse,
    "ref_bezier": _inputs_ref_bezier,
    "ref_sine": _inputs_ref_sine,
    "nested": _inputs_nested,
    "nested_lyapunov": _inputs_nested,
    "sliding": _inputs_sliding,
    "sliding_surface": _inputs_sliding,
    "stage_nested": stage_inputs(_inputs_nested),
    "stage_sliding": stage_inputs(_inputs_sliding),
}
#: the functions whose random-point parity and rejection rules this file checks; the
#: baselines' (same kinds of checks, their own samplers) are in test_baselines.py
PARITY_FUNCTIONS = [f for f in FUNCTIONS if f in INPUTS]


def _limits_row(**values):
    """A limits vector in the manifest's layout: ``values`` by name, the others default."""
    fields = MANIFEST["vectors"]["limits"]["fields"]
    return np.array([values.get(f["name"], float(f["default"])) for f in fields])


def _valid(kind, a):
    """Python's validity rule of a parameter vector (rows), as in parameters.py."""
    if kind is None:
        return np.ones(len(a), dtype=bool)
    tiny, huge = np.finfo(float).tiny, np.finfo(float).max
    if kind == "umax":  # a positive normal limit, or +inf (no limit); never NaN
        return np.all(a >= tiny, axis=1)
    if kind == "limits":  # per field, its declared flags: positive normal / 0 or positive
        ok = np.ones(len(a), dtype=bool)  # normal (nonnegative); finite unless infinite
        for i, f in enumerate(limits_vector(get_plant("beam_balance")).fields):
            c = a[:, i]
            ok &= np.isfinite(c) | (f.infinite & (c == np.inf))
            if f.positive:
                ok &= c >= tiny
            elif f.nonnegative:
                ok &= (c == 0) | (c >= tiny)
        return ok
    if kind == "plant":  # positive normal numbers, alpha1, alpha2 finite and normal
        Ce, J, l, m, g, r = (a[:, i] for i in range(6))
        with np.errstate(all="ignore"):
            alphas = [Ce / (J * l * l), m * g * r / J]
        return np.all(a >= tiny, axis=1) & np.all([(x >= tiny) & (x <= huge) for x in alphas],
                                                  axis=0)
    if kind == "sliding":
        return np.all(a >= tiny, axis=1)
    if kind == "nested":
        K, alpha, beta = a[:, 0], a[:, 1], a[:, 2]
        return np.all(a >= tiny, axis=1) & ~(alpha * K < 2 * beta * (1 - 1e-12))
    if kind == "bezier":
        return a[:, 3] > a[:, 2]
    if kind == "nested_integral":  # K, alpha, beta, gamma, omega: alpha K > 2 beta > 4 gamma
        K, alpha, beta, gamma = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
        return np.all(a >= tiny, axis=1) & (alpha * K > 2 * beta) & (beta > 2 * gamma)
    raise AssertionError(kind)


def expected_status(name, args, outputs):
    """Status the C must return, from the documented rules evaluated in NumPy."""
    n = len(args[0])
    st = np.zeros(n, dtype=int)

    def reject(mask, code):
        st[(st == OK) & mask] = code

    reject(~np.all([np.all(np.isfinite(a), axis=1) for a, kind in zip(args, VALIDITY[name])
                    if kind != "umax"], axis=0), NONFINITE)
    for a, kind in zip(args, VALIDITY[name]):
        reject(~_valid(kind, a), PARAM)
    first = args[0]
    # the plant vector of the input gain p: the controller's (plant_ctrl for the stages)
    plant = args[3] if name.startswith("stage_") else (args[2] if len(args) == 4 else args[-1])
    for rule in RULES[name]:
        if rule == "gap":
            reject(~(np.abs(np.sin(first[:, 0])) >= SIN_MIN), SINGULAR)
        elif rule == "low_gain":
            x1, x3 = first[:, 0], first[:, 2]
            with np.errstate(all="ignore"):
                p = 2 * alpha1(plant) * x3 / (plant[:, 6] * np.sin(x1) ** 2)
            reject(~(np.abs(p) >= P_MIN), LOW_GAIN)
        elif rule == "domain":
            with np.errstate(all="ignore"):
                W = first[:, 2] + alpha2(plant) * np.cos(first[:, 0])
            reject(~(W >= 0), DOMAIN)
    reject(~np.all([np.isfinite(o) for o in outputs], axis=0), OVERFLOW)
    return st


def _env(spec, args, mask=slice(None)):
    env = {}
    for kind, a in zip(spec.arg_kinds(), args):
        for i, s in enumerate(kind.symbols):
            env[s] = np.ascontiguousarray(a[mask, i])
    return env


def _lambdified(spec, env):
    syms = list(env)
    vals = [env[s] for s in syms]
    n = len(vals[0])
    out = []
    with np.errstate(all="ignore"):
        for _, e in spec.outputs + spec.aux:
            f = sp.lambdify(syms, e, modules="numpy")
            out.append(np.broadcast_to(np.asarray(f(*vals), dtype=float), (n,)))
    return out


#: the rejection classes each parity sample contains on purpose
REJECTED_IN_SAMPLES = {
    "plant_rhs": {SINGULAR}, "flat_map": {SINGULAR}, "h_p": {SINGULAR},
    "flat_inverse": {SINGULAR, DOMAIN}, "ref_bezier": {PARAM}, "ref_sine": set(),
    "nested": {SINGULAR, LOW_GAIN}, "sliding": {SINGULAR, LOW_GAIN},
    "nested_lyapunov": {SINGULAR, LOW_GAIN}, "sliding_surface": {SINGULAR, LOW_GAIN},
    "stage_nested": {SINGULAR, LOW_GAIN}, "stage_sliding": {SINGULAR, LOW_GAIN},
}


@pytest.fixture(scope="module")
def parity_runs(lib, specs, rng_factory):
    """For every function: inputs, C outputs and statuses, expected statuses."""
    runs = {}
    for k, name in enumerate(PARITY_FUNCTIONS):
        spec = specs[name]
        args = INPUTS[name](rng_factory(k))
        out, status = lib.batch(name, *args, check=False, fill=SENTINEL)
        py = _lambdified(spec, _env(spec, args))
        runs[name] = dict(args=args, out=out, status=status, py=py,
                          expected=expected_status(name, args, py))
    return runs


def test_every_function_has_a_parity_test():
    """No generated function escapes parity: this file's samplers or test_baselines'."""
    from test_baselines import INPUTS as BASELINE_INPUTS
    from test_limited import INPUTS as LIMITED_INPUTS
    from test_nested_integral_parity import INPUTS as NI_INPUTS
    from test_super_twisting_parity import INPUTS as ST_INPUTS

    others = set(BASELINE_INPUTS) | set(NI_INPUTS) | set(ST_INPUTS) | set(LIMITED_INPUTS)
    assert set(FUNCTIONS) == set(PARITY_FUNCTIONS) | others
    assert not set(PARITY_FUNCTIONS) & others


@pytest.mark.parametrize("name", PARITY_FUNCTIONS)
def test_c_rejects_exactly_the_points_python_rules_reject(parity_runs, name):
    run = parity_runs[name]
    st, exp = run["status"], run["expected"]
    bad = np.flatnonzero(st != exp)
    if bad.size:
        i = bad[0]
        pytest.fail(f"{name}: {bad.size} status mismatches; first at point {i}: C {st[i]}, "
                    f"expected {exp[i]}, inputs {[a[i].tolist() for a in run['args']]}")
    assert (st == OK).sum() >= 10_000, f"{name}: only {(st == OK).sum()} accepted points"
    # every rejection class the samples are built to contain does occur
    assert set(np.unique(st)) - {OK} == REJECTED_IN_SAMPLES[name]
    # rejected rows are untouched
    assert np.all(run["out"][st != OK] == SENTINEL)


@pytest.mark.parametrize("name", PARITY_FUNCTIONS)
def test_parity_c_vs_sympy(parity_runs, specs, name):
    """|C - SymPy| <= PARITY_RTOL * max(|SymPy|, rounding scale) on every accepted point."""
    run = parity_runs[name]
    spec = specs[name]
    ok = run["status"] == OK
    assert ok.sum() >= 10_000
    env = _env(spec, run["args"], ok)
    memo = {}
    for j, (oname, expr) in enumerate(spec.outputs):
        s = run["py"][j][ok]
        value, m = rounding_scale(expr, env, memo)
        # the rounding-scale evaluator agrees with lambdify (else its scale means nothing)
        assert_close(value, s, m, what=f"{name}.{oname} evaluator vs lambdify")
        assert_close(run["out"][ok, j], s, m, what=f"{name}.{oname} C vs SymPy")


def test_parity_points_reach_the_special_regions(parity_runs):
    """The parity samples do contain the regions they are meant to cover."""
    # nested: corners |q1| ~ beta and |q2 + sat(q1)| ~ alpha K (q from the C itself)
    run = parity_runs["nested_lyapunov"]
    ok = run["status"] == OK
    q = run["out"][ok, :3]
    K, alpha, beta = run["args"][3][ok, :3].T
    s = q[:, 1] + np.clip(q[:, 0], -beta, beta)
    near_inner = np.abs(np.abs(q[:, 0]) / beta - 1) < 1e-6
    near_outer = np.abs(np.abs(s) / (alpha * K) - 1) < 1e-6
    assert (near_inner & near_outer).sum() >= 300
    assert ((np.abs(q[:, 0]) > beta) & near_inner).sum() >= 100  # both sides of the corner
    assert ((np.abs(q[:, 0]) < beta) & near_inner).sum() >= 100
    # sliding: |sigma| tiny, and the C's sigma has the sign the points were built with
    run = parity_runs["sliding_surface"]
    ok = run["status"] == OK
    sig = run["out"][ok, 0]
    x, ref, plant, gains = (a[ok] for a in run["args"])
    e = flat_F(x, plant) - ref[:, :3]
    sig_hand = e[:, 2] + gains[:, 2] * e[:, 1] + gains[:, 1] * e[:, 0]
    tiny = np.abs(sig_hand) < 2e-3
    assert tiny.sum() >= 3000
    assert np.all(np.sign(sig[tiny]) == np.sign(sig_hand[tiny]))
    assert np.all(sig[tiny] != 0)
    # near the singular set: accepted points with |sin x1| < 1e-3 and small currents
    for name in ("plant_rhs", "nested", "sliding", "h_p"):
        run = parity_runs[name]
        ok = run["status"] == OK
        x = run["args"][0][ok]
        assert (np.abs(np.sin(x[:, 0])) < 1e-3).sum() >= 1000, name
        assert (np.abs(np.sin(x[:, 0])) < 2e-5).sum() >= 50, name
    low = parity_runs["nested"]
    assert (low["status"] == LOW_GAIN).sum() >= 50
    x = low["args"][0][low["status"] == OK]
    assert (np.abs(x[:, 2]) < 1e-4).sum() >= 300


def test_parity_criterion_detects_small_error(lib, specs, rng):
    """The tolerance is not vacuous: a controller off by a relative 1e-9 is flagged at
    the Lyapunov derivative V3' (whose scale is set by the cancellation h + p u), and
    the unperturbed closed loop, assembled here from the controller and the plant, is not."""
    ctrl = names.nested_saturation()
    q = ctrl["q"]
    D = names.scaled_coordinates

    def v3dot(delta):
        Fdot = names.closed_loop_flat_derivative(ctrl["u"] * (1 + delta))
        qdot = D(Fdot - controllers.REF[1:4, 0])
        return q[2] * qdot[2]

    spec = specs["nested_lyapunov"]
    args = _inputs_nested(rng)
    args = [a[:3000] for a in args]
    out, st = lib.batch("nested_lyapunov", *args, check=False)
    ok = st == OK
    env = _env(spec, args, ok)
    syms = list(env)
    j = [n for n, _ in spec.outputs].index("V3dot")
    for delta, should_fail in ((0, False), (sp.Float(1e-9), True)):
        expr = v3dot(delta)
        s = sp.lambdify(syms, expr, modules="numpy")(*[env[k] for k in syms])
        _, m = rounding_scale(expr, env)
        err = relative_error(out[ok, j], s, m)
        frac = np.mean(err > PARITY_RTOL)
        if should_fail:
            assert frac > 0.9, frac
        else:
            assert frac == 0, err.max()


# =========================================================================== status codes
def _base():
    """A valid single point for every function (inputs in manifest order)."""
    x = np.array([0.3, 0.1, 2.0])
    ref = np.array([0.3, 0.0, 0.0, 0.0])
    F = flat_F(x[None], PAPER_PLANT[None])[0]
    # baseline gains: (s + 1)^3, an LQR gain of any sign, the boundary layer's defaults
    lin, lqr, sbl = (np.array([1.0, 3.0, 3.0]), np.array([-0.9, 5.4, 0.5]),
                     np.array([1.5, 1.5, 1.0, 2.0]))
    # integral action: the state (x, z) and its declared default gains
    xa, ni = np.append(x, 0.01), np.array([1.0, 3.0, 1.2, 0.5, 5.5])
    st = np.array([2.449489742783178, 3.0, 1.0, 2.0])  # super_twisting defaults
    return {
        "plant_rhs": [x, np.array([1.0]), PAPER_PLANT],
        "flat_map": [x, PAPER_PLANT],
        "flat_inverse": [F, PAPER_PLANT],
        "h_p": [x, PAPER_PLANT],
        "ref_bezier": [np.array([1.0]), np.array([-0.1, 0.4, 0.0, 7.0])],
        "ref_sine": [np.array([1.0]), np.array([0.4, 0.1, math.pi / 4])],
        "nested": [x, ref, PAPER_PLANT, np.array([1.0, 3.0, 1.5, 1.0])],
        "sliding": [x, ref, PAPER_PLANT, np.array([20.0, 36.0, 24.0])],
        "nested_lyapunov": [x, ref, PAPER_PLANT, np.array([1.0, 3.0, 1.5, 1.0])],
        "sliding_surface": [x, ref, PAPER_PLANT, np.array([20.0, 36.0, 24.0])],
        "stage_nested": [x, ref, PAPER_PLANT, PAPER_PLANT, np.array([1.0, 3.0, 1.5, 1.0]),
                         np.array([math.inf])],
        "stage_sliding": [x, ref, PAPER_PLANT, PAPER_PLANT, np.array([20.0, 36.0, 24.0]),
                          np.array([30.0])],
        "linearizing": [x, ref, PAPER_PLANT, lin],
        "lqr": [x, ref, PAPER_PLANT, lqr],
        "sliding_bl": [x, ref, PAPER_PLANT, sbl],
        "linearizing_lyapunov": [x, ref, PAPER_PLANT, lin],
        "lqr_deviation": [x, ref, PAPER_PLANT, lqr],
        "sliding_bl_surface": [x, ref, PAPER_PLANT, sbl],
        "stage_linearizing": [x, ref, PAPER_PLANT, PAPER_PLANT, lin, np.array([np.inf])],
        "stage_lqr": [x, ref, PAPER_PLANT, PAPER_PLANT, lqr, np.array([30.0])],
        "stage_sliding_bl": [x, ref, PAPER_PLANT, PAPER_PLANT, sbl, np.array([30.0])],
        "nested_integral": [xa, ref, PAPER_PLANT, ni, np.array([30.0])],
        "nested_integral_lyapunov": [xa, ref, PAPER_PLANT, ni],
        "stage_nested_integral": [xa, ref, PAPER_PLANT, PAPER_PLANT, ni, np.array([np.inf])],
        "super_twisting": [xa, ref, PAPER_PLANT, st, np.array([30.0])],
        "super_twisting_surface": [xa, ref, PAPER_PLANT, st],
        "stage_super_twisting": [xa, ref, PAPER_PLANT, PAPER_PLANT, st, np.array([np.inf])],
        **{f"{n}_limited": [xa if n in ("nested_integral", "super_twisting") else x, ref,
                            PAPER_PLANT, g, _limits_row(gap_min=SIN_MIN, p_min=P_MIN, u_max=30.0)]
           for n, g in (("nested", np.array([1.0, 3.0, 1.5, 1.0])),
                        ("sliding", np.array([20.0, 36.0, 24.0])), ("linearizing", lin),
                        ("lqr", lqr), ("sliding_bl", sbl), ("nested_integral", ni),
                        ("super_twisting", st))},
    }


BASE = _base()


def _status(lib, name, args):
    s, out = lib.call_status(name, *args, fill=SENTINEL)
    if s != OK:
        assert np.all(out == SENTINEL), f"{name} wrote {out} with status {s}"
    return s


def _with(args, i, j, value):
    new = [a.copy() for a in args]
    new[i][j] = value
    return new


@pytest.mark.parametrize("name", FUNCTIONS)
def test_base_point_is_accepted(lib, name):
    s, out = lib.call_status(name, *BASE[name], fill=SENTINEL)
    assert s == OK and np.all(np.isfinite(out)) and not np.any(out == SENTINEL)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_nonfinite_input_returns_1_and_writes_nothing(lib, name):
    args = BASE[name]
    for i, a in enumerate(args):
        if VALIDITY[name][i] in ("umax", "limits"):  # +inf: none, NaN: ERR_PARAM
            continue
        for j in range(len(a)):
            for bad in (math.nan, math.inf, -math.inf):
                assert _status(lib, name, _with(args, i, j, bad)) == NONFINITE, (i, j, bad)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_invalid_parameter_returns_2_and_writes_nothing(lib, name):
    args = BASE[name]
    checked = 0
    for i, kind in enumerate(VALIDITY[name]):
        if kind in ("plant", "nested", "sliding", "linearizing", "nested_integral"):
            for j in range(len(args[i])):
                for bad in (0.0, -0.0, -1.0, -1e-300, 1e-310, 5e-324):  # subnormals too
                    assert _status(lib, name, _with(args, i, j, bad)) == PARAM, (i, j, bad)
                    checked += 1
        if kind == "umax":  # kills "umax <= 0 or NaN means no limit" (fails open)
            for bad in (math.nan, -math.nan, 0.0, -0.0, -1.0, -math.inf, 1e-310):
                assert _status(lib, name, _with(args, i, 0, bad)) == PARAM, bad
                checked += 1
            assert _status(lib, name, _with(args, i, 0, math.inf)) == OK
        if kind == "limits":  # no field fails open; +inf only in u_max (no voltage limit)
            for j in range(3):
                for bad in (math.nan, 0.0, -0.0, -1.0, -math.inf, 1e-310) + (
                        (math.inf,) if j < 2 else ()):
                    assert _status(lib, name, _with(args, i, j, bad)) == PARAM, (j, bad)
                    checked += 1
            assert _status(lib, name, _with(args, i, 2, math.inf)) == OK
        if kind == "plant":  # derived constants: alpha2 = m g r / J overflows, alpha1 underflows
            for j, v in ((3, 1e308), (2, 1e-200), (1, 1e305)):  # alpha1(J=1e305) subnormal
                assert _status(lib, name, _with(args, i, j, v)) == PARAM, (j, v)
                checked += 1
        if kind == "nested":  # alpha K < 2 beta; the boundary alpha K = 2 beta is valid
            for K, alpha, beta, code in ((1.0, 2.9, 1.5, PARAM), (0.5, 3.0, 1.5, PARAM),
                                         (1.0, 3.0 * (1 - 1e-9), 1.5, PARAM),
                                         (1.0, 3.0, 1.5, OK), (0.5, 6.0, 1.5, OK),
                                         (0.3, 2 * 0.7 / 0.3, 0.7, OK)):
                g = np.array([K, alpha, beta, 1.0])
                assert _status(lib, name, args[:i] + [g] + args[i + 1:]) == code, g
                checked += 1
        if kind == "linearizing":  # Routh: k2 k3 > k1; k2 k3 = k1 is marginal, rejected
            for k, code in (((9.0, 3.0, 3.0), PARAM), ((9.0 * (1 - 1e-12), 3.0, 3.0), OK),
                            ((1.0, 3.0, 3.0), OK)):
                assert _status(lib, name, args[:i] + [np.array(k)] + args[i + 1:]) == code, k
                checked += 1
        if kind == "nested_integral":  # strict: alpha K = 2 beta and beta = 2 gamma rejected
            for g, code in (((1.0, 2.4, 1.2, 0.5, 5.5), PARAM), ((1.0, 3.0, 1.2, 0.6, 5.5), PARAM),
                            ((1.0, 2.41, 1.2, 0.59, 5.5), OK)):
                assert _status(lib, name, args[:i] + [np.array(g)] + args[i + 1:]) == code, g
                checked += 1
        if kind == "bezier":
            for ti, tf in ((0.0, 0.0), (7.0, 0.0), (1.0, 1.0 - 1e-12)):
                p = np.array([-0.1, 0.4, ti, tf])
                assert _status(lib, name, [args[0], p]) == PARAM
                checked += 1
    if name == "ref_sine":  # no parameter rule: any finite sine is valid
        for p in ([0.4, 0.0, 0.0], [0.0, -1.0, -3.0]):
            assert _status(lib, name, [args[0], np.array(p)]) == OK
    else:
        assert checked > 0


@pytest.mark.parametrize("kind", ["plant", "nested", "sliding", "bezier"])
def test_c_parameter_rule_agrees_with_python_dataclasses(lib, rng, kind):
    """C status 2 exactly where the Python dataclass raises, near every boundary."""
    from maglev_sym.runtime import parameters as P

    n = 3000
    if kind == "plant":
        v = PAPER_PLANT * rng.uniform(0.5, 2, (n, 8))
        bad = rng.random((n, 8)) < 0.05
        v[bad] *= rng.choice([0.0, -1.0], bad.sum())
        cls, name, pos = P.PlantParams, "plant_rhs", 2
    elif kind == "nested":
        v = nested_gains(rng, n)
        v[:, 1] *= 1 + signed(rng, n, 0, 1e-11)  # straddle alpha K = 2 beta (1 - 1e-12)
        v[rng.random((n, 4)) < 0.02] *= -1
        cls, name, pos = P.NestedGains, "nested", 3
    elif kind == "sliding":
        v = sliding_gains(rng, n)
        bad = rng.random((n, 3)) < 0.05
        v[bad] *= rng.choice([0.0, -1.0], bad.sum())
        cls, name, pos = P.SlidingGains, "sliding", 3
    else:
        ti = rng.uniform(-5, 5, n)
        tf = ti + rng.choice([-1.0, 0.0, 1e-12, 1.0], n)
        v = np.column_stack([rng.uniform(-1, 1, (n, 2)), ti, tf])
        cls, name, pos = P.BezierReference, "ref_bezier", 1
    args = [np.broadcast_to(a, (n, len(a))).copy() for a in BASE[name]]
    args[pos] = v
    _, st = lib.batch(name, *args, check=False)
    py_ok = np.empty(n, dtype=bool)
    for k in range(n):
        try:
            cls(*map(float, v[k]))
            py_ok[k] = True
        except ValueError:
            py_ok[k] = False
    assert 0 < py_ok.sum() < n
    assert np.array_equal(st == PARAM, ~py_ok), np.flatnonzero((st == PARAM) == py_ok)[:5]
    assert np.all(st[py_ok] == OK)


GAP_FUNCTIONS = [n for n in FUNCTIONS if "gap" in RULES[n]]


@pytest.mark.parametrize("name", GAP_FUNCTIONS)
def test_zero_air_gap_returns_3(lib, name):
    args = BASE[name]
    for x1 in (0.0, -0.0, math.pi, -math.pi, 2 * math.pi, 5e-7, -9.99e-7):
        assert _status(lib, name, _with(args, 0, 0, x1)) == SINGULAR, x1
    # just outside the threshold the gap check passes
    s = _status(lib, name, _with(args, 0, 0, 2e-6))
    assert s != SINGULAR


CONTROLLERS = ["nested", "sliding", "nested_lyapunov", "sliding_surface", "linearizing", "lqr",
               "sliding_bl", "linearizing_lyapunov", "lqr_deviation", "sliding_bl_surface"]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_zero_current_returns_4_for_the_controllers(lib, name):
    args = BASE[name]
    for x3 in (0.0, -0.0, 1e-12, -1e-9):
        assert _status(lib, name, _with(args, 0, 2, x3)) == LOW_GAIN, x3


@pytest.mark.parametrize("name", ["plant_rhs", "flat_map", "h_p"])
def test_zero_current_is_a_valid_state_for_the_plant_functions(lib, name):
    s, out = lib.call_status(name, *_with(BASE[name], 0, 2, 0.0))
    assert s == OK
    if name == "h_p":
        assert out[1] == 0.0  # p = 2 alpha1 x3 / (L sin^2 x1) vanishes exactly


def test_flat_inverse_outside_the_domain_returns_5(lib):
    plant = PAPER_PLANT
    a2 = alpha2(plant)
    for F1 in (0.4, -0.4, 1.2, 2.5):
        for W in (-1e-9, -1.0, -100.0):
            F = np.array([F1, 0.0, W - a2 * math.cos(F1)])
            assert _status(lib, "flat_inverse", [F, plant]) == DOMAIN, (F1, W)


# Regression (found by this suite): the domain check of maglev_flat_inverse used to test
# Wm = F3 + (m g r / J) cos F1 >= 0 while the output took the root of the differently
# rounded F3 J + g m r cos F1; at the zero-current boundary the two disagreed in sign and
# the function reported MAGLEV_ERR_OVERFLOW (NaN).  The generator now checks the very
# radicand it takes the root of (codegen/spec.py).  Exact input that used to fail:
#   maglev_flat_inverse(F = [0.4, 0.0, -4.879228509630884], plant = Section 4) -> 6
def test_flat_inverse_at_the_zero_current_boundary_is_not_an_overflow(lib):
    a2 = alpha2(PAPER_PLANT)
    s, out = lib.call_status("flat_inverse", [0.4, 0.0, -4.879228509630884], PAPER_PLANT)
    assert -4.879228509630884 + a2 * math.cos(0.4) == 0.0  # exactly on the boundary
    assert s in (OK, DOMAIN), f"status {s}, out {out}"
    for F1 in (0.4, -0.4, 0.7, 0.1, 1.0):
        F3 = -a2 * math.cos(F1)
        for k in range(-6, 7):
            f3 = F3 + k * np.spacing(F3)
            s, out = lib.call_status("flat_inverse", [F1, 0.0, f3], PAPER_PLANT, fill=SENTINEL)
            assert s in (OK, DOMAIN), f"F = [{F1!r}, 0.0, {f3!r}] -> status {s}"
            if s == OK:
                assert 0.0 <= out[2] < 1e-6


def test_overflow_returns_6_and_writes_nothing(lib):
    big = np.array([0.3, 0.0, 1e200])
    assert _status(lib, "plant_rhs", [big, np.array([0.0]), PAPER_PLANT]) == OVERFLOW
    assert _status(lib, "flat_map", [big, PAPER_PLANT]) == OVERFLOW
    assert _status(lib, "h_p", [big, PAPER_PLANT]) == OVERFLOW
    tiny_T = np.array([-0.1, 0.4, 0.0, 1e-300])
    assert _status(lib, "ref_bezier", [np.array([0.5e-300]), tiny_T]) == OVERFLOW


def test_status_precedence(lib):
    """Non-finite (1) before parameter (2) before gap (3) before low gain (4)."""
    x, ref, plant, g = BASE["nested"]
    bad_plant = plant.copy()
    bad_plant[0] = -1
    bad_gain = np.array([1.0, 1.0, 1.5, 1.0])
    gap = np.array([0.0, 0.0, 0.0])
    nan_ref = np.array([math.nan, 0, 0, 0])
    assert _status(lib, "nested", [gap, nan_ref, bad_plant, bad_gain]) == NONFINITE
    assert _status(lib, "nested", [gap, ref, bad_plant, g]) == PARAM
    assert _status(lib, "nested", [gap, ref, plant, bad_gain]) == PARAM
    assert _status(lib, "nested", [gap, ref, plant, g]) == SINGULAR


_dptr = ctypes.POINTER(ctypes.c_double)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_null_pointer_returns_7(lib, name):
    arrays = [np.ascontiguousarray(a, dtype=float) for a in BASE[name]]
    out = np.full(lib.n_out(name), SENTINEL)
    ptrs = [a.ctypes.data_as(_dptr) for a in arrays] + [out.ctypes.data_as(_dptr)]
    fn = getattr(lib.raw, f"maglev_{name}")
    assert fn(*ptrs) == OK
    out[:] = SENTINEL
    for k in range(len(ptrs)):
        args = list(ptrs)
        args[k] = None
        assert fn(*args) == NULL, k
        assert np.all(out == SENTINEL)
    # batch: a NULL input gives status 7 for every point; a NULL status array gives -1
    bfn = getattr(lib.raw, f"maglev_{name}_batch")
    status = np.zeros(3, dtype=np.intc)
    sptr = status.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
    assert bfn(3, None, *ptrs[1:-1], None, sptr) == 3
    assert np.all(status == NULL)
    assert bfn(1, *ptrs, None) == -1


def test_nested_null_argument_via_ctypes(lib):
    x, ref, plant, g = (np.ascontiguousarray(a) for a in BASE["nested"])
    out = np.zeros(1)
    p = [a.ctypes.data_as(_dptr) for a in (x, ref, plant, g, out)]
    assert lib.raw.maglev_nested(p[0], None, p[2], p[3], p[4]) == NULL
    assert lib.raw.maglev_nested(None, p[1], p[2], p[3], p[4]) == NULL
    assert lib.raw.maglev_nested(p[0], p[1], p[2], p[3], None) == NULL


def test_call_raises_maglev_status_error(lib):
    x, ref, plant, g = BASE["nested"]
    with pytest.raises(MaglevStatusError) as info:
        lib.call("nested", _with(BASE["nested"], 0, 2, 0.0)[0], ref, plant, g)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.status == LOW_GAIN and err.index is None and err.function == "maglev_nested"
    assert "status 4" in str(err) and "MAGLEV_ERR_LOW_GAIN" in str(err)
    with pytest.raises(ValueError, match="status 3"):
        lib.call("flat_map", [0.0, 0.0, 1.0], plant)
    np.testing.assert_array_equal(lib.call("nested", x, ref, plant, g),
                                  lib.call_status("nested", x, ref, plant, g)[1])


def test_batch_raises_with_the_index_of_the_first_failing_point(lib):
    x, ref, plant, g = BASE["nested"]
    xs = np.tile(x, (6, 1))
    xs[2, 2] = 0.0      # low gain (4)
    xs[4, 0] = math.pi  # zero air gap (3)
    with pytest.raises(MaglevStatusError) as info:
        lib.batch("nested", xs, ref, plant, g)
    err = info.value
    assert err.index == 2 and err.status == LOW_GAIN
    assert "at point 2" in str(err) and "maglev_nested_batch" in str(err)
    out, st = lib.batch("nested", xs, ref, plant, g, check=False)
    assert st.tolist() == [0, 0, 4, 0, 3, 0]
    assert np.isnan(out[[2, 4]]).all() and np.isfinite(out[[0, 1, 3, 5]]).all()
    xs[2, 2] = 2.0
    with pytest.raises(MaglevStatusError, match="at point 4"):
        lib.batch("nested", xs, ref, plant, g)


# =========================================================================== build hygiene
def test_generated_c_compiles_warning_free_with_strict_flags():
    assert STRICT_FLAGS == ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
    assert GENERATED / "maglev.c" in C_SOURCES
    for src in C_SOURCES:
        res = compile_check([src], [GENERATED])
        assert res.returncode == 0, f"{src.name}:\n{res.stderr}"
        assert res.stderr == "", f"{src.name}:\n{res.stderr}"


EXTRA_WARNINGS = ["-Wconversion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes",
                  "-Wdouble-promotion", "-Wfloat-equal", "-Wcast-qual", "-Wundef"]


def test_generated_c_compiles_warning_free_with_extra_warnings():
    """Measured clean with gcc 12 for all of EXTRA_WARNINGS; a regression fails here
    and lists the warnings."""
    for src in C_SOURCES:
        res = compile_check([src], [GENERATED], STRICT_FLAGS + EXTRA_WARNINGS)
        warnings = sorted(set(re.findall(r"\[(-W[\w=-]+)\]", res.stderr)))
        assert res.returncode == 0 and res.stderr == "", \
            f"{src.name}: warnings {warnings}:\n{res.stderr}"


def test_compile_check_detects_a_warning(tmp_path):
    """Negative control: the strict build really is strict (an unused variable fails)."""
    src = tmp_path / "bad.c"
    src.write_text("int f(void);\nint f(void)\n{\n  int unused;\n  return 0;\n}\n")
    res = compile_check([src], [tmp_path])
    assert res.returncode != 0 and "unused" in res.stderr


def test_header_compiles_as_cpp(tmp_path):
    """The header's extern "C" guard: it is usable from C++ (skipped without g++)."""
    import shutil

    cxx = shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        pytest.skip("no C++ compiler")
    src = tmp_path / "use.cpp"
    src.write_text('#include "maglev.h"\nint main() { double o[1]; '
                   "return maglev_nested(0, 0, 0, 0, o) == MAGLEV_ERR_NULL ? 0 : 1; }\n")
    res = subprocess.run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                          f"-I{GENERATED}", str(src)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def _strip_c_comments(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


FORBIDDEN = re.compile(r"\b(malloc|calloc|realloc|free|alloca|printf|fprintf|sprintf|"
                       r"snprintf|puts|fopen|FILE|stdio|stdlib|exit|abort)\b")


def _file_scope_mutable(text):
    """Lines at column 0 that declare a variable: no '(' (not a function), no 'const'."""
    bad = []
    for line in _strip_c_comments(text).splitlines():
        if not re.match(r"[A-Za-z_]", line) or line.startswith("#"):
            continue
        if "(" in line or re.search(r"\bconst\b", line):
            continue
        if re.match(r"(typedef|struct|enum|union)\b", line) and "=" not in line:
            continue
        if line.startswith('extern "C"'):
            continue
        bad.append(line)
    return bad


def test_file_scope_variable_regex_can_fail():
    snippet = ("static double state;\nint counter = 0;\nstatic const double k = 1.0;\n"
               "static int f(void)\n{\n  double local;\n}\n")
    assert _file_scope_mutable(snippet) == ["static double state;", "int counter = 0;"]
    assert FORBIDDEN.search("  p = malloc(8);") and not FORBIDDEN.search("  freeze = 1;")


def test_generated_c_has_no_heap_stdio_or_global_mutable_state():
    """grep generated/maglev.c (and every other generated .c/.h) for heap and stdio use
    and for file-scope variables that are not const."""
    assert GENERATED / "maglev.c" in C_SOURCES and GENERATED / "maglev.h" in C_HEADERS
    own_headers = {h.name for h in C_HEADERS}
    for src in C_SOURCES:
        code = _strip_c_comments(src.read_text())
        assert FORBIDDEN.search(code) is None, (src.name, FORBIDDEN.search(code))
        includes = re.findall(r"#include\s*[<\"]([^>\"]+)", code)
        # only the C standard's math.h, stddef.h (NULL), float.h (DBL_MIN...) and string.h
        # (memcpy: all_finite reads the bit pattern of a double / float), and the
        # generated headers
        std = {"math.h", "stddef.h", "float.h", "string.h"}
        assert set(includes) <= std | own_headers, includes
        # every file that calls libm includes math.h (the CasADi ABI shim calls none)
        if re.search(r"\b(sin|cos|sqrt|fabs|isfinite)f?\(", code):
            assert "math.h" in includes, (src.name, includes)
    for path in C_SOURCES + C_HEADERS:
        assert _file_scope_mutable(path.read_text()) == [], path.name
    for h in C_HEADERS:
        header = _strip_c_comments(h.read_text())
        assert FORBIDDEN.search(header) is None, h.name
        # a header includes only generated headers (the simulator's includes the API's)
        # and math.h, for INFINITY (<PREFIX>NO_LIMIT, the stages' "no voltage limit"), and
        # stdint.h for the uint32_t tick count of the *_ticks entry points
        assert set(re.findall(r"#include\s*[<\"]([^>\"]+)", header)) <= own_headers | {
            "math.h", "stdint.h"}, h.name


def test_header_declares_every_manifest_function_and_status_code():
    header = (GENERATED / "maglev.h").read_text()
    for f in MANIFEST["functions"]:
        args = ", ".join(f"const double *{i['name']}" for i in f["inputs"])
        assert f"int {f['name']}({args}, double *out);" in header
        assert (f"long {f['name']}_batch(long n, {args}, double *out, int *status);"
                in header)
    for name, v in MANIFEST["status_codes"].items():
        assert re.search(rf"#define {name} {v['value']} ", header)
    assert MANIFEST["thresholds"] == {"MAGLEV_SIN_MIN": SIN_MIN, "MAGLEV_P_MIN": P_MIN}
    # 0..7 from the API, 8 and 9 from the simulator: one table, no gap in the codes
    assert [v["value"] for v in MANIFEST["status_codes"].values()] == list(range(10))


# =========================================================================== generator
def test_generator_refuses_an_undeclared_symbol():
    import casadi as ca

    x, zz = sp.symbols("x zz", real=True)
    with pytest.raises(UndeclaredSymbolError, match="zz") as info:
        to_casadi(x + zz * sp.sin(x), {x: ca.SX.sym("x")})
    assert isinstance(info.value, ValueError)
    # declared symbols are accepted
    X = ca.SX.sym("x")
    assert float(ca.Function("f", [X], [to_casadi(2 * sp.sin(x), {x: X})])(0.5)) == \
        pytest.approx(2 * math.sin(0.5), rel=1e-15)


def test_generator_refuses_a_spec_using_an_undeclared_input():
    """A function whose output uses u without declaring the input 'u' is refused."""
    from maglev_sym.paper.names import vector_field

    bad = FunctionSpec("bad", "x3' without u declared", ["x", "plant"],
                       [("x3dot", vector_field()[2])])
    with pytest.raises(UndeclaredSymbolError, match=r"\bu\b"):
        build_casadi_function(bad)
    with pytest.raises(UndeclaredSymbolError):
        render_all([bad])


def test_to_casadi_translation_is_numerically_faithful():
    """A small expression with every supported node type, CasADi vs SymPy."""
    import casadi as ca

    a, b = sp.symbols("a b", real=True)
    e = (sp.Min(sp.Max(a, -1), 1) + sp.sign(b) * sp.Abs(a) ** 3 / b**2 + sp.sqrt(b**2 + 1)
         - sp.cot(a) + sp.cos(b) ** -2 + sp.Rational(1, 3) * sp.exp(a) * sp.log(b**2)
         + (b**2 + 1) ** sp.Rational(3, 2))
    A, B = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("f", [A, B], [to_casadi(e, {a: A, b: B})])
    g = sp.lambdify([a, b], e, modules="numpy")
    for va, vb in ((0.3, -2.0), (-1.7, 0.5), (2.5, 3.0)):
        assert float(f(va, vb)) == pytest.approx(g(va, vb), rel=1e-14)


def _diff(name, committed, fresh):
    return "".join(difflib.unified_diff(committed.splitlines(keepends=True),
                                        fresh.splitlines(keepends=True),
                                        f"generated/{name} (committed)", f"{name} (fresh)"))


@pytest.fixture(scope="module")
def rendered(specs):
    return render_all(list(specs.values()))


def test_codegen_is_deterministic_and_matches_committed_files(rendered):
    """render_all(function_specs()) is byte-identical twice (fresh derivation each time)
    and equal to generated/ (compare-or-update: run `make codegen` on mismatch)."""
    again = render_all(function_specs())
    assert again == rendered
    committed = {p.name: p.read_text(encoding="utf-8") for p in GENERATED.iterdir()
                 if p.is_file()}
    assert set(committed) == set(rendered), "generated/ has extra or missing files"
    stale = {n: _diff(n, committed[n], rendered[n]) for n in rendered
             if committed[n] != rendered[n]}
    assert not stale, "generated/ is stale; run `make codegen`:\n" + "\n".join(stale.values())


def test_codegen_is_independent_of_hash_seed(tmp_path):
    """A fresh process with another PYTHONHASHSEED writes byte-identical files."""
    env = dict(os.environ, PYTHONHASHSEED="12345")
    code = "import sys; from maglev_sym.codegen import generate; generate(sys.argv[1])"
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path)], env=env,
                         capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 0, res.stderr
    for p in GENERATED.iterdir():
        fresh = (tmp_path / p.name).read_bytes()
        assert fresh == p.read_bytes(), _diff(p.name, p.read_text(), fresh.decode())


def test_write_stage_writes_what_render_returns(tmp_path, rendered):
    paths = write_files(rendered, tmp_path / "out")
    assert sorted(p.name for p in paths) == sorted(rendered)
    for p in paths:
        assert p.read_bytes() == rendered[p.name].encode("utf-8")
        assert b"\r\n" not in p.read_bytes()


TIMESTAMP = re.compile(r"\b(19|20)\d\d[-/.]\d\d[-/.]\d\d\b|\b\d\d:\d\d(:\d\d)?\b|"
                       r"\b(Mon|Tue|Wed|Thu|Fri|Sat|Sun|Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|"
                       r"Oct|Nov|Dec)\b|timestamp|generated (on|at)", re.I)


def test_every_generated_file_has_a_do_not_edit_banner_without_timestamp():
    names = sorted(p.name for p in GENERATED.iterdir() if p.is_file())
    assert {"CMakeLists.txt", "maglev.c", "maglev.h", "manifest.json"} <= set(names)
    for name in names:
        text = (GENERATED / name).read_text()
        if name.endswith(".json"):
            data = json.loads(text)
            assert data["generator"] == "maglev_sym.codegen"
            assert not TIMESTAMP.search(json.dumps({k: v for k, v in data.items()
                                                    if k != "functions"}))
            continue
        head = "\n".join(text.splitlines()[:5])
        first = text.splitlines()[0]
        assert "DO NOT EDIT" in first, f"{name}: first line {first!r}"
        assert first.startswith(("/*", "#"))
        assert "Generated by maglev_sym.codegen" in first
        assert not TIMESTAMP.search(head), f"{name}: {TIMESTAMP.search(head)} in banner"


def test_banner_hash_is_the_derivation_hash():
    """Each plant's C files carry the derivation hash of that plant's manifest."""
    seen = set()
    for man in sorted(GENERATED.glob("manifest*.json")):
        data = json.loads(man.read_text())
        h, stem = data["derivation_sha256"], data["prefix"][:-1]
        assert re.fullmatch(r"[0-9a-f]{64}", h)
        files = [p for p in C_SOURCES + C_HEADERS
                 if re.fullmatch(rf"{stem}(_f32|_sim|_casadi)?\.[ch]", p.name)]
        assert len(files) == 7, (man.name, files)  # API, float API, simulator (.c/.h), CasADi ABI
        for path in files:
            assert f"Derivation hash: {h}" in path.read_text(), path.name
        seen.update(files)
    assert seen == set(C_SOURCES + C_HEADERS)

