"""The measurements of the embedded report: run every check, keep going on errors.

:func:`collect` returns the results that :mod:`.report` renders into docs/EMBEDDED.md.
"""

from __future__ import annotations

import math
import time
import traceback
from pathlib import Path

import numpy as np

from . import cross, fuzz, pil, pil_data, pil_step, sanitize, single, static_analysis
from . import precision as P
from . import precision_sets as S
from .toolchain import TARGETS, ToolMissingError, build_dir

__all__ = ["collect"]


def _safe(name, fn, errors):
    t0 = time.monotonic()
    try:
        res = fn()
    except ToolMissingError as exc:
        errors[name] = f"not run: {exc}"
        res = None
    except Exception as exc:  # report it in the document, keep going
        errors[name] = f"failed: {exc}\n{traceback.format_exc(limit=3)}"
        res = None
    print(f"  {name}: {time.monotonic() - t0:.1f} s" + (f" ({errors[name][:120]})"
                                                         if name in errors else ""))
    return res


def collect(base: Path | None = None, fuzz_seconds: float = 20.0, n_points: int = 20000) -> dict:
    """Run every check; return the results (None where a check could not run)."""
    base = base or build_dir("embedded_report")
    errors: dict = {}
    r: dict = {"errors": errors, "base": base}
    print("embedded report:")
    r["lexical"] = _safe("lexical float check", single.lexical_float_check, errors)
    r["host_compile"] = _safe("host strict compile", single.host_compile_checks, errors)
    r["objects"] = _safe("cross objects", lambda: cross.cross_report(base / "cross"), errors)
    r["fma"] = _safe("contraction", lambda: {s: single.fma_count(s, out=base)
                                             for s in ("c99", "gnu99")}, errors)
    r["footprint"] = _safe("footprint", lambda: {
        (t, o): cross.footprint(t, base / "cross", o) for t in TARGETS for o in ("-O2", "-Os")},
        errors)

    def _precision():
        adm = [P.compare(n, inp, s) for (n, s), inp in S.admissible_sets(n_points).items()]
        tsets, runs = S.trajectory_sets()
        traj = [P.compare(n, inp, s) for (n, s), inp in tsets.items()]
        ctrl = {}
        for label, ((c, ref, _, _), res) in runs.items():
            inputs = S.trajectory_inputs(c, ref, res)[c]
            ctrl[label] = _controller_with_input_rounding(c, inputs)
        return adm, traj, runs, ctrl

    r["precision"] = _safe("float vs double", _precision, errors)
    data = _safe("pil record", pil_data.record, errors)
    r["pil"] = {}
    for t in pil.PIL_BOARDS:
        if data is not None:
            r["pil"][t] = _safe(f"pil {t}", lambda t=t: pil.run_pil(t, base, data), errors)
    r["pil_step"] = _safe("pil step", lambda: pil_step.run_step_pil("cortex-m4f", base), errors)
    r["static"] = _safe("static analysis", lambda: static_analysis.run_static_analysis(
        base=base), errors)
    r["sanitize"] = _safe("sanitizers", lambda: sanitize.run_sanitize(base), errors)
    r["fuzz"] = _safe("fuzzing", lambda: fuzz.run_fuzz(fuzz_seconds, base), errors)
    return r


def _controller_with_input_rounding(controller, inputs):
    """Float controller on float-rounded inputs vs double controller on the exact inputs.

    For the sliding controller, points where rounding the inputs flips sign(sigma) are
    counted and left out (u jumps by 2 W / p there by design)."""
    ld, lf = P.libraries()
    xf = P.to_float_inputs(inputs)
    uf, sf = lf.batch(controller, *xf, check=False)
    ud, sd = ld.batch(controller, *inputs, check=False)
    ok = (sf == 0) & (sd == 0)
    flips = 0
    if controller == "sliding":
        gf, _ = lf.batch("sliding_surface", *xf, check=False)
        gd, _ = ld.batch("sliding_surface", *inputs, check=False)
        flip = np.sign(gf[:, 0]) != np.sign(gd[:, 0])
        flips = int((ok & flip).sum())
        ok &= ~flip
    e = np.abs(uf[ok, 0].astype(float) - ud[ok, 0])
    return {"max_rel": float(np.max(e / np.abs(ud[ok, 0]))) if ok.any() else math.nan,
            "max_abs": float(e.max()) if ok.any() else math.nan,
            "max_u": float(np.abs(ud[ok, 0]).max()) if ok.any() else math.nan,
            "sign_flips": flips}
