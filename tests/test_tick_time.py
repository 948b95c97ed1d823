"""The tick-count time entry points ``maglevf_ref_<name>_ticks`` do not freeze (issue 15, item 4).

The float API's ``maglevf_ref_sine(const float *t, ...)`` takes the time as a float: at
t = 86,400 s, t + 0.001f == t.  ``maglevf_ref_sine_ticks(&ticks, &tick, refp, out)`` takes a
uint32 tick count and the tick period and never rounds the time to one float.  Here, with
the generated float (and double) library compiled on the host and called via ctypes, the
result is compared with the reference's SymPy derivatives evaluated in 60-digit mpmath at
the exact time ``ticks * tick`` (the float value of ``tick``), over tick counts up to
2^32 - 1 at 1 ms (49.7 days).

The bound (u = 2^-24, sine y* = c + a sin(w t), n periods removed by the reduction):

    |error of d_k| <= u (a w^k (4 pi + 8 + 16 n u) + 2 |c| [k = 0])

(the reduced time's rounding and the kernel's w t product: 2 pi u each in phase; the
double-float time and period: 16 n u^2 in phase; sinf/cosf 2u, the k + 1 products by a
and w, the sum with c: 6u, relative to a w^k).  Mutants killed: the old float-time path
(``maglevf_ref_sine((float)ticks * tick)``) breaks the same bound; a reduction that drops
the period's low part (pl = 0) or the time's low part breaks it at large tick counts; a
wrong period is refused by the generator (``check_time_reduction``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import math
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from maglev_sym.references import REFERENCES, check_time_reduction, t
from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

REPO = Path(__file__).resolve().parents[1]
GEN = REPO / "generated"
U = 2.0 ** -24
OK, NONFINITE, PARAM, OVERFLOW, NULL = 0, 1, 2, 6, 7
TICK = float(np.float32(1e-3))  # the float value a firmware passes for 1 ms
MAX_TICKS = 2 ** 32 - 1


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = find_compiler()
    if not cc or not shutil.which(cc):
        pytest.fail("no C compiler")
    d = tmp_path_factory.mktemp("ticks")
    so = d / "libticks.so"
    subprocess.run([cc, *STRICT_FLAGS, "-fPIC", "-shared", str(GEN / "maglev_f32.c"),
                    str(GEN / "maglev.c"), "-I", str(GEN), "-o", str(so), "-lm"], check=True)
    return ctypes.CDLL(str(so))


def _fn(lib, name, T):
    f = getattr(lib, name)
    P = ctypes.POINTER(T)
    if name.endswith("_ticks"):
        f.argtypes = [ctypes.POINTER(ctypes.c_uint32), P, P, P]
    else:
        f.argtypes = [P, P, P]
    f.restype = ctypes.c_int
    return f


def _arr(T, vals):
    return (T * len(vals))(*vals)


def call_ticks(lib, ref, ticks, tick, refp, T=ctypes.c_float, prefix="maglevf_"):
    f = _fn(lib, f"{prefix}ref_{ref}_ticks", T)
    out = _arr(T, [-7777.0] * 4)
    s = f(ctypes.byref(ctypes.c_uint32(ticks)), _arr(T, [tick]), _arr(T, refp), out)
    return s, list(out)


def call_time(lib, ref, time, refp, T=ctypes.c_float, prefix="maglevf_"):
    f = _fn(lib, f"{prefix}ref_{ref}", T)
    out = _arr(T, [-7777.0] * 4)
    s = f(_arr(T, [time]), _arr(T, refp), out)
    return s, list(out)


@functools.cache
def _exact_fns(ref):
    r = REFERENCES[ref]
    return [sp.lambdify([t, r.vector.symbols], d, modules="mpmath") for d in r.derivatives()]


def exact(ref, ticks, tick, refp):
    """The derivatives at t = ticks * tick, in 60-digit arithmetic (SymPy, mpmath)."""
    import mpmath

    mpmath.mp.dps = 60
    fns = _exact_fns(ref)
    tt = mpmath.mpf(ticks) * mpmath.mpf(tick)
    return [float(f(tt, [mpmath.mpf(v) for v in refp])) for f in fns]


def tick_counts(seed=20261216, n=600):
    """0, 1, 2^32 - 1, and counts log-uniform over [1, 2^32) and uniform near the end."""
    rng = np.random.default_rng(seed)
    a = np.exp(rng.uniform(0, math.log(MAX_TICKS), n)).astype(np.uint64)
    b = rng.integers(MAX_TICKS - 10 ** 8, MAX_TICKS, n // 2, dtype=np.uint64)
    c = 86_400_000 + np.arange(0, 200)  # one day at 1 ms, tick by tick
    return sorted({0, 1, MAX_TICKS, *map(int, a), *map(int, b), *map(int, c)})


def sine_bound(refp, ticks, tick):
    c, a, w = refp[0], refp[1], abs(refp[2])
    n = math.floor(ticks * tick * w / (2 * math.pi))
    return [U * (a * w ** k * (4 * math.pi + 8 + 16 * n * U) + (2 * abs(c) if k == 0 else 0))
            for k in range(4)]


def f32(v):
    return [float(np.float32(x)) for x in v]


SINE_PARAMS = [f32([0.4, 0.1, math.pi / 4]), f32([0.0, 1.0, 2 * math.pi * 50.0]),
               f32([-0.2, 0.3, 3.7]), f32([0.1, 0.2, -0.9])]


@pytest.mark.parametrize("refp", SINE_PARAMS, ids=["paper", "50Hz", "3.7rad/s", "negative_w"])
def test_sine_ticks_within_bound_to_49_days(lib, refp):
    worst = 0.0
    for k in tick_counts():
        s, out = call_ticks(lib, "sine", k, TICK, refp)
        assert s == OK, (k, s)
        want = exact("sine", k, TICK, refp)
        bound = sine_bound(refp, k, TICK)
        for j in range(4):
            err = abs(out[j] - want[j])
            assert err <= bound[j], f"ticks {k}, d{j}: error {err:.3g} > bound {bound[j]:.3g}"
            worst = max(worst, err / bound[j])
    assert worst > 0.01  # the comparison is live (the float result is not the exact one)


def test_old_float_time_path_freezes(lib):
    """The mutant the bound kills: a float time (ticks * 1 ms in float) breaks it past a day."""
    refp = SINE_PARAMS[0]
    bad = 0
    counts = [k for k in tick_counts() if k >= 86_400_000]
    for k in counts:
        tf = float(np.float32(np.float32(k) * np.float32(TICK)))
        s, out = call_time(lib, "sine", tf, refp)
        assert s == OK
        want, bound = exact("sine", k, TICK, refp), sine_bound(refp, k, TICK)
        bad += any(abs(out[j] - want[j]) > bound[j] for j in range(4))
    assert bad > 0.9 * len(counts)
    # and literally frozen: one tick later, the same float time
    assert np.float32(86_400.0) + np.float32(TICK) == np.float32(86_400.0)
    s1 = call_ticks(lib, "sine", 86_400_000, TICK, refp)[1]
    s2 = call_ticks(lib, "sine", 86_400_001, TICK, refp)[1]
    assert s1[0] != s2[0]  # the tick path moves by one tick


def test_double_ticks_match_exact(lib):
    """The double API's entry point (for symmetry): double rounding level."""
    refp = [0.4, 0.1, math.pi / 4]
    for k in tick_counts(n=100):
        s, out = call_ticks(lib, "sine", k, 1e-3, refp, ctypes.c_double, "maglev_")
        assert s == OK
        want = exact("sine", k, 1e-3, refp)
        for j in range(4):
            assert abs(out[j] - want[j]) <= 2.0 ** -49 * (1 + refp[1] * refp[2] ** j), (k, j)


def test_bezier_after_a_day(lib):
    """A transition starting 40 days in: the tick path gives the float kernel's result for
    the same transition starting at 0 at the exact time from the origin rounded to float or
    one of its two float neighbours (the double-float time is exact to |t| 2^-46, 5e-8 s
    here), while the float-time path is off by the time's rounding (0.25 s at 3.5e6 s)."""
    t0 = float(np.float32(40 * 86_400.0))
    refp = f32([-0.1, 0.4, t0, t0 + 7.0])
    at_zero = f32([-0.1, 0.4, 0.0, 7.0])
    scale = [abs(refp[1] - refp[0]) / 7.0 ** k for k in range(4)]
    start = int(round(t0 / TICK))
    err_new = err_old = 0.0
    for k in [start + i for i in range(-1000, 8000, 37)]:
        want = exact("bezier", k, TICK, refp)
        s, out = call_ticks(lib, "bezier", k, TICK, refp)
        assert s == OK
        # the exact time from the origin, rounded once to float (Python's exact rationals)
        r = np.float32(float(Fraction(k) * Fraction(TICK) - Fraction(t0)))
        near = [np.nextafter(r, np.float32(-1e9)), r, np.nextafter(r, np.float32(1e9))]
        assert (OK, out) in [call_time(lib, "bezier", float(v), at_zero) for v in near], k
        s2, old = call_time(lib, "bezier", float(np.float32(np.float32(k) * np.float32(TICK))),
                            refp)
        assert s2 == OK
        err_new = max(err_new, max(abs(out[j] - want[j]) / scale[j] for j in range(4)))
        err_old = max(err_old, max(abs(old[j] - want[j]) / scale[j] for j in range(4)))
    assert err_old > 10 * err_new  # the mutant: a float time


@pytest.mark.parametrize("prefix,T", [("maglevf_", ctypes.c_float), ("maglev_", ctypes.c_double)])
def test_error_paths(lib, prefix, T):
    """Bad tick periods (declared positive: NaN, 0, < 0, subnormal -> 2 or 1), NULL -> 7, a
    time beyond the representable -> 6; nothing written on error."""
    sine = [0.4, 0.1, math.pi / 4]
    tiny = 1e-40 if T is ctypes.c_float else 1e-310
    cases = [(math.nan, sine, NONFINITE), (math.inf, sine, NONFINITE), (0.0, sine, PARAM),
             (-1e-3, sine, PARAM), (tiny, sine, PARAM),
             (1e-3, [0.4, math.nan, 1.0], NONFINITE)]
    for tick, refp, want in cases:
        s, out = call_ticks(lib, "sine", 5, tick, refp, T, prefix)
        assert s == want, (tick, refp, s)
        assert out == [-7777.0] * 4
    # bezier: t_f <= t_i is a declared violation
    s, out = call_ticks(lib, "bezier", 5, 1e-3, [0.0, 1.0, 3.0, 3.0], T, prefix)
    assert (s, out) == (PARAM, [-7777.0] * 4)
    # a time no double-float can hold: ticks * tick beyond T_MAX / 2^14
    huge = 3e38 if T is ctypes.c_float else 1e308
    for ref, refp in (("sine", sine), ("bezier", [0.0, 1.0, 0.0, 7.0])):
        s, out = call_ticks(lib, ref, MAX_TICKS, huge, refp, T, prefix)
        assert (s, out) == (OVERFLOW, [-7777.0] * 4), ref
    f = _fn(lib, f"{prefix}ref_sine_ticks", T)
    k, tk, rp, o = ctypes.c_uint32(1), _arr(T, [1e-3]), _arr(T, sine), _arr(T, [-7777.0] * 4)
    for args in ((None, tk, rp, o), (ctypes.byref(k), None, rp, o), (ctypes.byref(k), tk, None, o),
                 (ctypes.byref(k), tk, rp, None)):
        assert f(*args) == NULL
    assert list(o) == [-7777.0] * 4


def test_generator_refuses_a_wrong_period():
    """A period that is not a symmetry (pi / w) or a missing instant is refused."""
    sine, bez = REFERENCES["sine"], REFERENCES["bezier"]
    w = sine.vector.symbols[2]
    with pytest.raises(ValueError, match="period"):
        check_time_reduction(dataclasses.replace(sine, period=lambda: sp.pi / w))
    with pytest.raises(ValueError, match="time origin"):
        check_time_reduction(dataclasses.replace(bez, instants=("t_i",)))
    for r in REFERENCES.values():
        check_time_reduction(r)


def test_every_reference_has_its_ticks_function():
    """Both plants' headers, both precisions, one entry per registered reference."""
    for stem, pre in (("maglev", "MAGLEV_"), ("ball", "BALL_")):
        for h, fp in ((f"{stem}.h", stem), (f"{stem}_f32.h", stem + "f")):
            text = (GEN / h).read_text()
            for r in REFERENCES:
                assert f"int {fp}_ref_{r}_ticks(const uint32_t *ticks" in text, (h, r)
                assert f"X(ref_{r}_ticks, ref_{r}, {r})" in text
            assert f"#define {pre}NTICK_FUNCTIONS {len(REFERENCES)}" in text


if __name__ == "__main__":  # the table of docs/C_CONTRACT.md: error / bound, measured
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        so = Path(d) / "libticks.so"
        subprocess.run([find_compiler(), *STRICT_FLAGS, "-fPIC", "-shared",
                        str(GEN / "maglev_f32.c"), str(GEN / "maglev.c"), "-I", str(GEN), "-o",
                        str(so), "-lm"], check=True)
        h = ctypes.CDLL(str(so))
        for refp in SINE_PARAMS:
            worst, worst_abs, old = 0.0, [0.0] * 4, 0.0
            for k in tick_counts():
                out = call_ticks(h, "sine", k, TICK, refp)[1]
                want, b = exact("sine", k, TICK, refp), sine_bound(refp, k, TICK)
                for j in range(4):
                    worst = max(worst, abs(out[j] - want[j]) / b[j])
                    worst_abs[j] = max(worst_abs[j], abs(out[j] - want[j]))
                if k >= 86_400_000:
                    tf = float(np.float32(np.float32(k) * np.float32(TICK)))
                    o = call_time(h, "sine", tf, refp)[1]
                    old = max(old, max(abs(o[j] - want[j]) / b[j] for j in range(4)))
            print(refp, f"error/bound {worst:.3f}", [f"{x:.2e}" for x in worst_abs],
                  f"old path error/bound {old:.3g}")
