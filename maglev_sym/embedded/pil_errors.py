"""Processor-in-the-loop error paths: every rejected input, run on the target.

One job: the C tables of :func:`.cases.adversarial_calls` for the PIL firmware
(``pil_data.c``: function index, expected status, every argument) and the verdict on the
firmware's ``E`` lines (status as documented, outputs -- pre-filled with a sentinel --
untouched), so that the target runs the error paths, not only status 0.
"""

from __future__ import annotations

import math

import numpy as np

from ..spec.status import Status
from . import api
from .cases import adversarial_calls

__all__ = ["write_tables", "judge"]


def _lit_any(v: float, ctype: str) -> str:
    """Exact literal of ``v`` in ``ctype``, NaN and infinities included (<math.h> macros)."""
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return float(v).hex() if ctype == "double" else float(np.float32(v)).hex() + "f"


def write_tables(L: list, H: list) -> None:
    """The error-path calls (:func:`.cases.adversarial_calls`) as C tables: function index
    (manifest order), expected status, and every argument flattened (width pil_adv_w)."""
    calls = adversarial_calls()
    names = api.function_names()
    mp = api.plant().macro_prefix
    w = max(sum(len(a) for a in c.args) for c in calls)
    rows = [[v for a in c.args for v in a] + [0.0] * (w - sum(len(a) for a in c.args))
            for c in calls]
    L.append(f"const long pil_adv_n = {len(calls)};")
    L.append(f"const long pil_adv_w = {w};")
    L.append(f"const int pil_adv_fn[{len(calls)}] = {{"
             + ", ".join(str(names.index(c.fn)) for c in calls) + "};")
    L.append(f"const int pil_adv_status[{len(calls)}] = {{"
             + ", ".join(f"{mp}{c.status}" for c in calls) + "};")
    for ctype, name in (("double", "pil_adv_d"), ("float", "pil_adv_f")):
        body = ",\n".join(", ".join(_lit_any(v, ctype) for v in r) for r in rows)
        L.append(f"const {ctype} {name}[{len(calls) * w}] = {{\n{body}\n}};")
    H += ["", "/* error paths: function index, expected status, arguments (width pil_adv_w) */",
          "extern const long pil_adv_n, pil_adv_w;",
          "extern const int pil_adv_fn[], pil_adv_status[];",
          "extern const double pil_adv_d[];", "extern const float pil_adv_f[];"]


def judge(parsed: dict) -> dict:
    """Per variant: calls made, wrong statuses, calls that wrote an output on error, and
    the first few offending calls (function, what, status, expected)."""
    calls = adversarial_calls()
    out = {}
    for v in ("f", "d"):
        got = {i: parsed.get("E", {}).get((v, i)) for i in range(len(calls))}
        bad = []
        wrong = written = missing = 0
        for i, c in enumerate(calls):
            if got[i] is None:
                missing += 1
                continue
            s, untouched = got[i]
            want = int(Status[c.status])
            wrong += s != want
            written += s != 0 and untouched != 1
            if (s != want or (s != 0 and untouched != 1)) and len(bad) < 5:
                bad.append(f"{c.fn} [{c.what}]: status {s}, expected {want}, "
                           f"outputs untouched {untouched}")
        out[v] = {"calls": len(calls) - missing, "missing": missing, "wrong_status": wrong,
                  "written": written, "statuses": sorted({int(Status[c.status]) for c in calls}),
                  "examples": bad}
    return out
