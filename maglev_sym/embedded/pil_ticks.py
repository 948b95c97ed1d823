"""Processor-in-the-loop rows of the tick-count time entry points (``*_ref_<name>_ticks``).

One job: the C tables of the calls (``pil_data.c``: function index in the header's
``MAGLEV_FOR_EACH_TICK_FUNCTION``, tick count, expected status per variant, tick period
and parameters) and the verdict on the firmware's ``T`` lines.  Error rows: NaN and
+-inf in the tick period and in each parameter (``ERR_NONFINITE``), every declared
violation of the tick period and of the reference's vector (``ERR_PARAM``, from
:func:`.cases.invalid_vectors`), a time beyond what a double-float holds
(``ERR_OVERFLOW``); outputs must stay untouched.  Accuracy rows: the declared defaults at
tick counts up to 2^32 - 1 (49.7 days at 1 ms); the target's float result must be within
64 u of the derivative's scale (u = 2^-24; the scale: max |d_k| of the exact reference
over [0, 8] s) of the exact value (60-digit mpmath at t = ticks * tick).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..references import REFERENCES, TICK, t
from ..spec.status import Status
from . import api
from .cases import invalid_vectors

__all__ = ["tick_calls", "write_tables", "judge", "ACCURACY_TICKS"]

ACCURACY_TICKS = (0, 1, 999, 86_400_000, 86_400_001, 2 ** 31, 3_000_000_000, 2 ** 32 - 1)
U = 2.0 ** -24


def _lit(v: float, ctype: str) -> str:
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return float(v).hex() if ctype == "double" else float(np.float32(v)).hex() + "f"


def tick_calls() -> list[tuple[int, int, tuple, str, str, str]]:
    """``(function index, ticks, (tick, *refp), status float, status double, what)``."""
    dflt = api.header_defaults()
    m = api.manifest()
    inv = invalid_vectors()
    out = []
    for fi, f in enumerate(m.get("tick_functions", [])):
        kind = f["kind"]
        tick0, p0 = list(TICK.defaults), list(dflt[kind])

        def row(what, st_f, st_d, ticks=1000, tick=tick0, p=p0, fi=fi):
            out.append((fi, ticks, tuple(tick) + tuple(p), st_f, st_d, what))

        for v in (math.nan, math.inf, -math.inf):
            row(f"tick = {v}", "ERR_NONFINITE", "ERR_NONFINITE", tick=[v])
            for e in range(len(p0)):
                p = list(p0)
                p[e] = v
                row(f"{kind}[{e}] = {v}", "ERR_NONFINITE", "ERR_NONFINITE", p=p)
        for i in inv:
            if i.kind == TICK.name:
                row(i.what, "ERR_PARAM", "ERR_PARAM", tick=list(i.values))
            elif i.kind == kind:
                row(i.what, "ERR_PARAM", "ERR_PARAM", p=list(i.values))
        # float: a 3e38 s tick is beyond FLT_MAX / 2^14 (no split); double: 1.3e48 s is a
        # double-double (three passes of up to 2^53 periods reduce it)
        row("ticks = 2^32 - 1, tick = 3e38 s", "ERR_OVERFLOW", "OK", ticks=2 ** 32 - 1,
            tick=[3e38])
        for k in ACCURACY_TICKS:
            row(f"accuracy, ticks = {k}", "OK", "OK", ticks=k)
    return out


def write_tables(L: list, H: list) -> None:
    """The calls of :func:`tick_calls` as C tables (width ``pil_tk_w``)."""
    calls = tick_calls()
    mp = api.plant().macro_prefix
    n = len(calls)
    w = max(len(c[2]) for c in calls)
    rows = [list(c[2]) + [0.0] * (w - len(c[2])) for c in calls]
    L += [f"const long pil_tk_n = {n};", f"const long pil_tk_w = {w};",
          f"const int pil_tk_fn[{n}] = {{" + ", ".join(str(c[0]) for c in calls) + "};",
          f"const uint32_t pil_tk_ticks[{n}] = {{" + ", ".join(f"{c[1]}u" for c in calls)
          + "};",
          f"const int pil_tk_status_f[{n}] = {{" + ", ".join(f"{mp}{c[3]}" for c in calls)
          + "};",
          f"const int pil_tk_status_d[{n}] = {{" + ", ".join(f"{mp}{c[4]}" for c in calls)
          + "};"]
    for ctype, name in (("double", "pil_tk_d"), ("float", "pil_tk_f")):
        body = ",\n".join(", ".join(_lit(v, ctype) for v in r) for r in rows)
        L.append(f"const {ctype} {name}[{n * w}] = {{\n{body}\n}};")
    H += ["", "/* tick-count time entry points: function index (FOR_EACH_TICK_FUNCTION), ticks,",
          " * expected status per variant, tick period then parameters (width pil_tk_w) */",
          "#include <stdint.h>",
          "extern const long pil_tk_n, pil_tk_w;",
          "extern const int pil_tk_fn[], pil_tk_status_f[], pil_tk_status_d[];",
          "extern const uint32_t pil_tk_ticks[];",
          "extern const double pil_tk_d[];", "extern const float pil_tk_f[];"]


@functools.cache
def _exact_fns(kind: str):
    import sympy as sp

    r = REFERENCES[kind]
    return [sp.lambdify([t, r.vector.symbols], d, modules="mpmath") for d in r.derivatives()]


def _exact(kind, ticks, tick, refp):
    import mpmath

    mpmath.mp.dps = 60
    tt = mpmath.mpf(ticks) * mpmath.mpf(tick)
    return [float(f(tt, [mpmath.mpf(v) for v in refp])) for f in _exact_fns(kind)]


@functools.cache
def _scale(kind, refp):
    ts = np.linspace(0.0, 8.0, 257)
    vals = np.array([_exact(kind, 1, float(t), refp) for t in ts])
    return np.max(np.abs(vals), axis=0)


def judge(parsed: dict) -> dict:
    """Per variant: calls made, wrong statuses, outputs written on error, and (float) the
    largest accuracy error in units of 64 u times the scale (must be <= 1)."""
    calls = tick_calls()
    kinds = [f["kind"] for f in api.manifest().get("tick_functions", [])]
    out = {}
    for v in ("f", "d"):
        wrong = written = missing = 0
        worst = 0.0
        bad = []
        for i, (fi, ticks, args, st_f, st_d, what) in enumerate(calls):
            got = parsed.get("T", {}).get((v, i))
            if got is None:
                missing += 1
                continue
            s, untouched, vals = got
            want = int(Status[st_f if v == "f" else st_d])
            wrong += s != want
            written += s != 0 and untouched != 1
            if (s != want or (s != 0 and untouched != 1)) and len(bad) < 5:
                bad.append(f"{kinds[fi]} [{what}]: status {s}, expected {want}")
            if s == 0 and what.startswith("accuracy") and v == "f":
                tick = float(np.float32(args[0]))
                refp = [float(np.float32(x)) for x in args[1:]]
                want_v = _exact(kinds[fi], ticks, tick, refp)
                sc = _scale(kinds[fi], tuple(refp))
                worst = max(worst, max(abs(float(g) - e) / (64 * U * max(c, 1e-30))
                                       for g, e, c in zip(vals, want_v, sc)))
        out[v] = {"calls": len(calls) - missing, "missing": missing, "wrong_status": wrong,
                  "written": written, "examples": bad}
        if v == "f":
            out[v]["accuracy_ratio"] = worst
    return out
