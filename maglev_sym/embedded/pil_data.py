"""The data of the processor-in-the-loop run (:mod:`.pil`): the host closed loop the
firmware replays, written as exact hex floating literals into ``pil_data.c`` /
``pil_data.h``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runtime.bindings import load_library
from ..runtime.simulation import simulate
from ..symbolic.equilibrium import equilibrium_current
from . import api, pil_errors, pil_ticks, points
from .cases import model_mismatch

__all__ = ["SUBSET_STRIDE", "LOOP_T", "LOOP_DT", "PIL_UMAX", "PilData", "record", "write_data"]

SUBSET_STRIDE = 16
LOOP_T = 2.0
LOOP_DT = 1e-3
#: the fused stages on the subset: the controller's model plant_ctrl differs from the
#: plant (:func:`.cases.model_mismatch`, an admissible random model within about 10 %),
#: and the limit is active at part of the recorded loop
PIL_UMAX = 25.0


def _lit_d(v: float) -> str:
    v = float(v)
    if not math.isfinite(v) and v != math.inf:  # +inf: a limit's "none" (NO_LIMIT)
        raise ValueError(f"non-finite value {v} in PIL data")
    return v.hex() if v != math.inf else "(double)INFINITY"


def _lit_f(v: float) -> str:
    return float(np.float32(v)).hex() + "f" if v != math.inf else "INFINITY"


def _array(ctype: str, name: str, values, lit) -> str:
    vals = np.asarray(values, dtype=float).reshape(-1)
    body = ",\n".join(", ".join(lit(v) for v in vals[i:i + 4]) for i in range(0, len(vals), 4))
    return f"const {ctype} {name}[{len(vals)}] = {{\n{body}\n}};\n"


@dataclass
class PilData:
    t: np.ndarray
    x: np.ndarray
    r: np.ndarray
    sub: np.ndarray  # indices of the subset
    points: dict  # per-point kind -> (m, len) values on the subset
    params: dict  # parameter kind -> value
    x0: np.ndarray
    loop_steps: int


def record(t_final: float = 16.0) -> PilData:
    """The host closed loop whose states and references the firmware replays."""

    x0 = np.array([0.4, 0.0, equilibrium_current(0.4)])
    res = simulate("nested", "sine", tuple(x0), t_final=t_final)
    if not res.completed:
        raise RuntimeError(f"host closed loop did not complete: {res.status}")
    ld = load_library()
    params = points.parameter_values(plant_ctrl=model_mismatch(), umax=[PIL_UMAX])
    pts = points.trajectory_points(res, "sine", params, ld)
    sub = np.arange(0, len(res.t), SUBSET_STRIDE)
    return PilData(res.t, res.x, pts["ref"], sub, {k: v[sub] for k, v in pts.items()}, params,
                   x0, int(round(LOOP_T / LOOP_DT)))


def write_data(data: PilData, path: Path) -> Path:
    """``pil_data.c`` and ``pil_data.h`` next to it: every value as an exact hex literal
    (float arrays pre-rounded), and one ``pil_arg_<kind>`` (double and float values, row
    stride: the kind's length per point, 0 for a parameter) per kind of the manifest."""
    kinds = api.vector_kinds()
    L = ['/* Written by maglev_sym.embedded.pil -- do not edit. */', "#include <math.h>",
         '#include "maglev.h"', '#include "pil_data.h"', ""]
    H = ["/* Data of the processor-in-the-loop run, written by maglev_sym.embedded.pil from a",
         " * host closed-loop run (hex floating literals: exact) -- do not edit. */",
         "#ifndef MAGLEV_PIL_DATA_H", "#define MAGLEV_PIL_DATA_H", "",
         "/* the recorded closed loop: n states and references (double, and rounded to float);",
         " * a subset of m points with the value of every argument kind */",
         "extern const long pil_n, pil_m;",
         "extern const double pil_xd[], pil_rd[];", "extern const float pil_xf[], pil_rf[];", "",
         "/* one argument kind: values (double, float); stride per point (0: a parameter) */",
         "typedef struct { const double *d; const float *f; long stride; } PilArg;",
         "extern const PilArg pil_arg_none;"]
    L.append(f"const long pil_n = {len(data.t)};")
    L.append(f"const long pil_m = {len(data.sub)};")
    L.append(_array("double", "pil_xd", data.x, _lit_d))
    L.append(_array("double", "pil_rd", data.r, _lit_d))
    L.append(_array("float", "pil_xf", data.x, _lit_f))
    L.append(_array("float", "pil_rf", data.r, _lit_f))
    L.append("const PilArg pil_arg_none = {0, 0, 0};")
    for k, meta in kinds.items():
        per_point = k in data.points
        arr = data.points[k] if per_point else data.params[k]
        if np.asarray(arr).size != (len(data.sub) if per_point else 1) * meta["length"]:
            raise ValueError(f"PIL data of kind {k} has the wrong size")
        pre = "pil_s_" if per_point else "pil_p_"
        L.append(_array("double", f"{pre}{k}", arr, _lit_d))
        L.append(_array("float", f"{pre}{k}f", arr, _lit_f))
        L.append(f"const PilArg pil_arg_{k} = {{{pre}{k}, {pre}{k}f, "
                 f"{meta['length'] if per_point else 0}}};")
        H.append(f"extern const double {pre}{k}[];")
        H.append(f"extern const float {pre}{k}f[];")
        H.append(f"extern const PilArg pil_arg_{k};")
    pil_errors.write_tables(L, H)
    pil_ticks.write_tables(L, H)
    L.append(_array("double", "pil_x0", data.x0, _lit_d))
    L.append(f"const double pil_dt = {_lit_d(LOOP_DT)};")
    L.append(f"const long pil_loop_steps = {data.loop_steps};")
    H += ["", "/* closed loops run on the target: initial state, step, number of steps */",
          "extern const double pil_x0[], pil_dt;", "extern const long pil_loop_steps;", "",
          "#endif", ""]
    path = Path(path)
    path.write_text("\n".join(L) + "\n")
    path.with_name("pil_data.h").write_text("\n".join(H))
    return path
