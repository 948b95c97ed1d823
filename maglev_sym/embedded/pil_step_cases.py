"""The cases of the step API's processor-in-the-loop (:mod:`.pil_step`), written as C.

One case per plant of :func:`~maglev_sym.plants.plants` and controller of
:func:`~maglev_sym.controllers.controllers`: the float firmware step
(``<pf><controller>_init`` / ``_step``, ``generated/<stem>_fw_f32.c``) with the declared
default gains for that plant, the plant's declared parameters, ``|u| <= U_MAX`` and the
plant's observer bandwidth, sampled every ``TS``; the plant in double
(``<p>fw_plant_advance``, ``N_SUB`` RK4 steps of ``DT`` per sample).  Two scenarios, the
paper's (:data:`~maglev_sym.analysis.tracking.HORIZON`): the sine reference from the
firmware oscillator (``<pf>fw_sine_osc_*``) and the Bezier reference from the checked API's
``<pf>ref_bezier_ticks`` at ``k TS``, each from rest at the reference's start.

:func:`write_cases` prints ``pil_step_cases.c``: every value a hex literal, a designated
initializer per struct (a field renamed in the generator is a compile error here), and
per case the wrappers of ``pil_step.h`` that read SysTick around the one call they time.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from ..analysis.tracking import HORIZON
from ..controllers import controllers
from ..files.atomic_io import atomic_write_text
from ..plants import plants
from ..references import REFERENCES, t
from ..runtime.bindings import manifest_path
from ..runtime.firmware_bindings import measured_indices
from ..spec.status import Status
from ..symbolic.equilibrium import equilibrium_state
from ..symbolic.observer import derive_observer
from .toolchain import generated_dir

__all__ = ["TS", "DT", "N_SUB", "U_MAX", "SCENARIOS", "GRID_LEVELS", "GRID_Z", "StepCase",
           "StepPlant", "step_plants", "step_cases", "write_cases", "generated_sources"]

TS, DT, N_SUB, U_MAX = 5e-3, 1e-3, 5, 30.0
#: scenario index -> reference name (the order of pil_step.h: 0 oscillator, 1 Bezier)
SCENARIOS = ("sine", "bezier")
#: grid levels per state over its declared range (the ends are its corners)
GRID_LEVELS = 7
#: integral states of the grid (controllers with states; 0 for the others)
GRID_Z = (-0.05, 0.0, 0.05)


def generated_sources(g: Path | None = None) -> list[Path]:
    """Every plant's checked and firmware API sources (double and float) in ``g``
    (default ``generated/``)."""
    g = Path(g) if g is not None else generated_dir()
    return [g / f"{p.file_stem}{v}.c" for p in plants().values()
            for v in ("", "_f32", "_fw", "_fw_f32")]


def _f(v: float) -> str:
    v = float(np.float32(v))
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return "NAN" if math.isnan(v) else v.hex() + "f"


def _d(v: float) -> str:
    return float(v).hex()


def _arr(ctype: str, name: str, values, lit) -> str:
    vals = np.asarray(values, dtype=float).reshape(-1)
    return f"static const {ctype} {name}[{len(vals)}] = {{{', '.join(lit(v) for v in vals)}}};"


def _init(ctype: str, name: str, names, values, lit) -> str:
    body = ", ".join(f".{n} = {lit(v)}" for n, v in zip(names, values, strict=True))
    return f"static const {ctype} {name} = {{{body}}};"


@dataclass
class StepPlant:
    """One plant of the PIL: its data and test inputs (``bad_status``: the status each
    refused sample must get)."""

    plant: object
    x0: dict
    steps: dict
    grid_x: np.ndarray
    grid_r: np.ndarray
    bad_y: np.ndarray
    bad_r: np.ndarray
    bad_status: list = field(default_factory=list)


@dataclass(frozen=True)
class StepCase:
    plant: int
    controller: str


def _reference_at(plant, name: str, times) -> np.ndarray:
    ref = REFERENCES[name]
    syms = ref.vector.symbols
    fn = sp.lambdify([t, *syms], ref.derivatives(), "math")
    vals = plant.default_reference(ref)
    return np.array([[float(v) for v in fn(float(tk), *vals)] for tk in times])


def _grid(plant) -> tuple[np.ndarray, np.ndarray]:
    """States on a GRID_LEVELS^n grid over state_range; references of both scenarios."""
    axes = [np.linspace(lo, hi, GRID_LEVELS) for lo, hi in plant.state_range]
    gx = np.array(np.meshgrid(*axes, indexing="ij")).reshape(plant.n, -1).T
    w = plant.default_reference(REFERENCES["sine"])[2]
    period = 2 * math.pi / w
    bz = plant.default_reference(REFERENCES["bezier"])
    tb = [bz[2] + (bz[3] - bz[2]) * s for s in (0.25, 0.5, 0.75)]
    gr = np.vstack([_reference_at(plant, "sine", [period * s for s in (0, .25, .5, .75)]),
                    _reference_at(plant, "bezier", tb)])
    return gx, gr


def _bad(plant, y_ok, r_ok):
    """Samples the step must refuse: each measurement beyond its range's ends, NaN and
    infinite measurements and references."""
    meas = measured_indices(plant)
    ys, rs, st = [], [], []
    for j, i in enumerate(meas):
        lo, hi = plant.state_range[i]
        for v in (hi + (hi - lo), lo - (hi - lo), math.nan, math.inf, -math.inf):
            y = list(y_ok)
            y[j] = v
            ys.append(y)
            rs.append(r_ok)
            st.append(int(Status.ERR_NONFINITE if not math.isfinite(v) else Status.ERR_RANGE))
    for j in range(len(r_ok)):
        for v in (math.nan, math.inf):
            r = list(r_ok)
            r[j] = v
            ys.append(list(y_ok))
            rs.append(r)
            st.append(int(Status.ERR_NONFINITE))
    return np.array(ys), np.array(rs), st


def step_plants() -> list[StepPlant]:
    """The plants of the registry with their scenarios, grid and refused samples."""
    out = []
    for plant in plants().values():
        if plant.n + 1 > 4 or len(measured_indices(plant)) != 2:
            raise ValueError(f"{plant.name}: pil_step.h holds 2 measurements and 4 reference "
                             "derivatives")
        x0, steps = {}, {}
        for name in SCENARIOS:
            y0 = _reference_at(plant, name, [0.0])[0, 0]
            x0[name] = np.array(equilibrium_state(y0, None, plant), dtype=float)
            steps[name] = int(round(HORIZON[name] / TS))
        gx, gr = _grid(plant)
        y_ok = x0["sine"][list(measured_indices(plant))]
        by, br, st = _bad(plant, y_ok, gr[0])
        out.append(StepPlant(plant, x0, steps, gx, gr, by, br, st))
    return out


def step_cases() -> list[StepCase]:
    """Every (plant, controller) of the registries, plants outermost."""
    return [StepCase(i, c) for i in range(len(plants())) for c in controllers()]


def _plant_c(i: int, sp_: StepPlant) -> list[str]:
    p = sp_.plant
    pd, pf = p.prefix, p.float_prefix
    ref = [f"d{k}" for k in range(p.n + 1)]
    sine = REFERENCES["sine"]
    L = [f"/* plant {i}: {p.name} */",
         _init(f"{pd}fw_plant_t", f"p{i}_d", p.params.names, p.params.defaults, _d),
         _init(f"{pf}fw_plant_t", f"p{i}_f", p.params.names, p.params.defaults, _f),
         _init(f"{pf}fw_limits_t", f"p{i}_lim", ("u_max", "observer_bandwidth"),
               (U_MAX, p.observer_bandwidth), _f),
         _init(f"{pf}fw_sine_t", f"p{i}_sine", sine.vector.names,
               p.default_reference(sine), _f),
         _arr("float", f"p{i}_bezier", p.default_reference(REFERENCES["bezier"]), _f),
         _arr("float", f"p{i}_pv", p.params.defaults, _f),
         _arr("float", f"p{i}_sv", p.default_reference(sine), _f)]
    L += [_arr("double", f"p{i}_x0_{k}", sp_.x0[n], _d) for k, n in enumerate(SCENARIOS)]
    L += [_arr("float", f"p{i}_{n}", getattr(sp_, n), _f)
          for n in ("grid_x", "grid_r", "bad_y", "bad_r")]
    copy = " ".join(f"r[{k}] = rr.{n};" for k, n in enumerate(ref))
    L += [f"static int p{i}_advance(const double *x, double u, double *xn)",
          f"{{\n  return {pd}fw_plant_advance(x, u, &p{i}_d, pil_dt, {N_SUB}L, xn);\n}}",
          f"static int p{i}_osc_init(void)",
          f"{{\n  return {pf}fw_sine_osc_init(&pil_osc.p{i}, &p{i}_sine, pil_ts);\n}}",
          f"static int p{i}_osc_next(float *r, uint32_t *ticks)",
          f"{{\n  {pf}fw_ref_t rr;\n  uint32_t t0;\n  uint32_t t1;\n  int s;\n"
          f"  t0 = PIL_CLOCK();\n  s = {pf}fw_sine_osc_next(&pil_osc.p{i}, &rr);\n"
          f"  t1 = PIL_CLOCK();\n  *ticks = PIL_TICKS(t0, t1);\n"
          f"  if (s == 0) {{\n    {copy}\n  }}\n  return s;\n}}",
          f"static int p{i}_bezier_at(uint32_t k, float *r, uint32_t *ticks)",
          f"{{\n  uint32_t t0;\n  uint32_t t1;\n  int s;\n  t0 = PIL_CLOCK();\n"
          f"  s = {pf}ref_bezier_ticks(&k, &pil_ts, p{i}_bezier, r);\n  t1 = PIL_CLOCK();\n"
          f"  *ticks = PIL_TICKS(t0, t1);\n  return s;\n}}",
          f"static int p{i}_ref_sine(uint32_t k, float *r, uint32_t *ticks)",
          f"{{\n  float t = (float)k * pil_ts;\n  uint32_t t0;\n  uint32_t t1;\n  int s;\n"
          f"  t0 = PIL_CLOCK();\n  s = {pf}ref_sine(&t, p{i}_sv, r);\n  t1 = PIL_CLOCK();\n"
          f"  *ticks = PIL_TICKS(t0, t1);\n  return s;\n}}", ""]
    return L


def _checked_args(p, c, i: int, j: int) -> tuple[str, int]:
    """The arguments of the checked law ``<pf><controller>`` of case j, plant i (from the
    manifest's argument kinds) and the index of u among its outputs."""
    m = json.loads(manifest_path(generated_dir(), p).read_text())
    f = next(f for f in m["functions"] if f["name"] == f"{p.prefix}{c.name}")
    arg = {"ref": "r", "plant": f"p{i}_pv", "umax": "&pil_umax", c.name: f"c{j}_gv"}
    out = [arg.get(k, "xa") if k == "x" or k.startswith("xa") or k in arg else None
           for k in f["args"]]
    if None in out:
        raise ValueError(f"{f['name']}: an argument kind pil_step_cases does not know: "
                         f"{f['args']}")
    return ", ".join(out), f["outputs"].index("u")


def _case_c(j: int, case: StepCase, sp_: StepPlant) -> list[str]:
    p, c = sp_.plant, controllers()[case.controller]
    pf, i, cn = p.float_prefix, case.plant, c.name
    meas = [p.state[k].name for k in measured_indices(p)]
    chain = derive_observer(p).chain
    gains = c.gains_for(p).as_array()
    ctx = f"pil_ctx.c{j}"
    ym = " ".join(f"ym.{n} = y[{k}];" for k, n in enumerate(meas))
    rr = " ".join(f"rr.d{k} = r[{k}];" for k in range(p.n + 1))
    est = " ".join(f"{ctx}.obs.xhat[{k}] = x[{s}]; {ctx}.obs.phi_prev[{k}] = 0.0f;"
                   for k, s in enumerate(chain))
    zset = " ".join(f"{ctx}.z[{k}] = z;" for k in range(len(c.states))) or "(void)z;"
    args, iu = _checked_args(p, c, i, j)
    return [f"/* case {j}: {p.name}, {cn} */",
            _init(f"{pf}{cn}_gains_t", f"c{j}_gains", c.gains.names, gains, _f),
            _arr("float", f"c{j}_gv", gains, _f),
            f"static int c{j}_init(void)",
            f"{{\n  return {pf}{cn}_init(&{ctx}, &p{i}_f, &c{j}_gains, &p{i}_lim, pil_ts);\n}}",
            f"static int c{j}_step(const float *y, const float *r, float *u, uint32_t *ticks)",
            f"{{\n  {pf}fw_meas_t ym;\n  {pf}fw_ref_t rr;\n  uint32_t t0;\n  uint32_t t1;\n"
            f"  int s;\n  {ym}\n  {rr}\n  t0 = PIL_CLOCK();\n"
            f"  s = {pf}{cn}_step(&{ctx}, &ym, &rr, u);\n  t1 = PIL_CLOCK();\n"
            f"  *ticks = PIL_TICKS(t0, t1);\n  return s;\n}}",
            f"static void c{j}_set(const float *x, float z)",
            f"{{\n  {est}\n  {ctx}.started = 1;\n  {zset}\n}}",
            f"static int c{j}_state(float *xa)",
            f"{{\n  return {pf}{cn}_state(&{ctx}, xa);\n}}",
            f"static int c{j}_checked(const float *xa, const float *r, float *u, uint32_t *ticks)",
            f"{{\n  float out[8];\n  uint32_t t0;\n  uint32_t t1;\n  int s;\n"
            f"  t0 = PIL_CLOCK();\n  s = {pf}{cn}({args}, out);\n  t1 = PIL_CLOCK();\n"
            f"  *ticks = PIL_TICKS(t0, t1);\n  if (s == 0) {{\n    *u = out[{iu}];\n  }}\n"
            f"  return s;\n}}",
            f"static const void *c{j}_ctx(unsigned long *n)",
            f"{{\n  *n = (unsigned long)sizeof {ctx};\n  return &{ctx};\n}}", ""]


def write_cases(path: Path) -> tuple[list[StepPlant], list[StepCase]]:
    """Write ``pil_step_cases.c`` (the tables of ``pil_step.h``); return what it holds."""
    sps, cases = step_plants(), step_cases()
    heads = [f'#include "{s.plant.file_stem}{v}.h"' for s in sps for v in ("_fw", "_fw_f32")]
    L = ["/* Written by maglev_sym.embedded.pil_step_cases -- do not edit: the cases of the",
         " * step API's processor-in-the-loop (pil_step.h), every value a hex literal. */",
         "#include <math.h>", "#include <stdint.h>", "", '#include "pil_step.h"', *heads, "",
         f"static const float pil_ts = {_f(TS)};", f"static const double pil_dt = {_d(DT)};",
         f"static const float pil_umax = {_f(U_MAX)};",
         "static union {", *[f"  {s.plant.float_prefix}fw_sine_osc_t p{i};"
                             for i, s in enumerate(sps)], "} pil_osc;",
         "static union {", *[f"  {sps[c.plant].plant.float_prefix}{c.controller}_ctx_t c{j};"
                             for j, c in enumerate(cases)], "} pil_ctx;", ""]
    for i, s in enumerate(sps):
        L += _plant_c(i, s)
    for j, c in enumerate(cases):
        L += _case_c(j, c, sps[c.plant])
    rows = []
    for i, s in enumerate(sps):
        meas = ", ".join(str(k) for k in measured_indices(s.plant))
        rows.append(
            f'  {{"{s.plant.name}", {s.plant.n}, {{{meas}}}, p{i}_advance, p{i}_osc_init, '
            f"p{i}_osc_next, p{i}_bezier_at, p{i}_ref_sine, {{p{i}_x0_0, p{i}_x0_1}}, "
            f"{{{', '.join(str(s.steps[n]) for n in SCENARIOS)}}}, p{i}_grid_x, "
            f"{len(s.grid_x)}, p{i}_grid_r, {len(s.grid_r)}, p{i}_bad_y, p{i}_bad_r, "
            f"{len(s.bad_y)}}},")
    L += ["const pil_plant_t pil_plants[] = {", *rows, "};",
          f"const int pil_n_plants = {len(sps)};", "const pil_case_t pil_cases[] = {",
          *[f'  {{{c.plant}, "{c.controller}", c{j}_init, c{j}_step, c{j}_set, c{j}_state, '
            f"c{j}_checked, c{j}_ctx}}," for j, c in enumerate(cases)], "};",
          f"const int pil_n_cases = {len(cases)};",
          f"const float pil_grid_z[] = {{{', '.join(_f(z) for z in GRID_Z)}}};",
          f"const int pil_n_grid_z = {len(GRID_Z)};", ""]
    atomic_write_text(Path(path), "\n".join(L))
    return sps, cases
