"""``make bench``: how fast the generated C is, next to what a user would otherwise use.

Writes ``docs/BENCHMARKS.md`` (every number in it is measured by this run) and prints
a summary.  Workload: the paper's sinusoid experiment from a well-posed initial state,
x0 = (0.4 rad, 0, equilibrium current), x1* = 0.4 + 0.1 sin(pi t / 4), paper
parameters and gains, 10 s at dt = 1 ms (10,000 RK4 steps, 40,000 controller
evaluations), for the nested-saturation and the sliding-mode controller.

Usage: ``.venv/bin/python benchmarks/run.py [--out docs/BENCHMARKS.md] [--quick]``.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime
import filecmp
import functools
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import callgrind  # noqa: E402
import fused  # noqa: E402
import harness  # noqa: E402
import loops  # noqa: E402
from harness import Stats, fmt_time  # noqa: E402

import maglev_sym as ms  # noqa: E402
from maglev_sym.bindings import _dptr, _iptr, load_library  # noqa: E402
from maglev_sym.build import STRICT_FLAGS, find_compiler  # noqa: E402
from maglev_sym.experiments import equilibrium_current  # noqa: E402
from maglev_sym.parameters import PAPER_NESTED, PAPER_PLANT, PAPER_SLIDING, SineReference  # noqa: E402

T_FINAL, DT = 10.0, 1e-3
N_STEPS = int(round(T_FINAL / DT))
X0 = (0.4, 0.0, equilibrium_current(0.4))
CONTROLLERS = ("nested", "sliding")
CTRL_ID = {"nested": 0, "sliding": 1}
REF_SINE = 1
RTOL, ATOL = 1e-8, 1e-10
GEN, HW = "generated C, maglev_simulate (one C call)", "hand-written C, hw_simulate (one C call)"
@dataclass(frozen=True)
class WhatIf:
    """A what-if build of benchmarks/whatif.c: a prototype of one generator change."""

    key: str
    label: str
    parent: str | None
    defines: tuple
    extra_sources: tuple = ()  # more files of benchmarks/ to compile with whatif.c
    header: str | None = None  # fused kernels from benchmarks/fused.py: "stage" | "prepare"
    needs_shipped_stage: bool = False  # uses generated/'s own maglev_k_stage_* kernels


WHATIF = [
    WhatIf("A", "what-if A: the checked ref, controller and plant API called per stage, as "
           "maglev_sim.c before fused stages", None, ("WI_LIB_ONLY",), ("whatif_checked.c",)),
    WhatIf("B", "what-if B: A with fmin/fmax inline", "A", ("WI_LIB_ONLY", "WI_MINMAX"),
           ("whatif_checked.c",)),
    WhatIf("C", "what-if C: B + kernels called directly, parameters checked once per run", "B",
           ("WI_MINMAX",)),
    WhatIf("D", "what-if D: C + the 3 kernels inlined into the loop (compiler shares sin/cos)",
           "C", ("WI_MINMAX", "WI_FUSED")),
    WhatIf("E", "what-if E: C + one fused stage kernel (ca.cse over ref + controller + plant)",
           "C", ("WI_MINMAX", "WI_STAGE_KERNEL"), header="stage"),
    WhatIf("F", "what-if F: E + the fused kernel inlined into the loop", "E",
           ("WI_MINMAX", "WI_STAGE_KERNEL", "WI_FUSED"), header="stage"),
    WhatIf("G", "what-if G: F + parameter-only operations in a once-per-run prepare kernel", "F",
           ("WI_MINMAX", "WI_STAGE_KERNEL", "WI_FUSED", "WI_PREPARE"), header="prepare"),
    # on the generator's own fused stage (maglev_k_stage_*), if generated/ has one
    WhatIf("H", "what-if H: the generated fused stage kernel called unchecked, parameters "
           "checked once per run", "gen", ("WI_STAGE_KERNEL", "WI_SHIPPED_STAGE"),
           needs_shipped_stage=True),
    WhatIf("I", "what-if I: H inlined into the loop", "H",
           ("WI_STAGE_KERNEL", "WI_SHIPPED_STAGE", "WI_FUSED"), needs_shipped_stage=True),
]

SIM_ARGTYPES = [ctypes.c_int, ctypes.c_int] + [_dptr] * 5 + [
    ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double] + [_dptr] * 5 + [
    ctypes.POINTER(ctypes.c_long), _dptr]


@functools.cache
def specs() -> dict:
    """``{name: FunctionSpec}`` of the generator (the derivation, run once)."""
    from maglev_sym.codegen.spec import function_specs

    return {sp_.name: sp_ for sp_ in function_specs()}


def layout(name: str) -> list[str]:
    """Names of the values a generated kernel writes to its buffer: outputs, then aux."""
    sp_ = specs()[name]
    return [n for n, _ in sp_.outputs] + [n for n, _ in sp_.aux]


def layout_defines() -> list[str]:
    """The kernels' buffer layout for whatif.c (it calls the kernels directly)."""
    out = []
    for name, tag in (("nested", "NESTED"), ("sliding", "SLIDING")):
        lay = layout(name)
        out += [f"WI_NBUF_{tag}={len(lay)}", f"WI_P_{tag}={lay.index('p')}"]
    out += [f"WI_NBUF_PLANT={len(layout('plant_rhs'))}", f"WI_NBUF_REF={len(layout('ref_sine'))}"]
    st = shipped_stage_layout()
    if st:
        out += [f"WI_NBUF_STAGE={st['n']}", f"WI_STAGE_U={st['u']}", f"WI_STAGE_P={st['p']}",
                f"WI_STAGE_SIN={st['sin']}"]
    return out


def shipped_stage_layout() -> dict | None:
    """Buffer layout of the generator's own fused stage kernels, if it has them (else None)."""
    lays = []
    for c in CONTROLLERS:
        name = f"stage_{c}"
        if name not in specs():
            return None
        gain = "nested" if c == "nested" else "sliding"
        if specs()[name].args != ["x", "ref", "plant", "plant_ctrl", gain, "umax"]:
            return None
        lay = layout(name)
        if lay[:3] != ["xdot1", "xdot2", "xdot3"] or not {"u", "p", "sin_gap"} <= set(lay):
            return None
        lays.append({"n": len(lay), "u": lay.index("u"), "p": lay.index("p"),
                     "sin": lay.index("sin_gap")})
    return lays[0] if lays[0] == lays[1] else None


def gains_of(controller: str) -> np.ndarray:
    return (PAPER_NESTED if controller == "nested" else PAPER_SLIDING).as_array()


def log(msg: str) -> None:
    print(msg, flush=True)


# ---------------------------------------------------------------- C closed loops
class CLoop:
    """One C ``*_simulate`` function with preallocated logs (the workload's arrays)."""

    def __init__(self, fn, controller: str, n_steps: int = N_STEPS, hold: int = 0,
                 u_max: float = 0.0):
        self.fn, self.ctrl, self.n = fn, CTRL_ID[controller], n_steps
        self.hold, self.u_max = hold, u_max
        rows = n_steps + 1
        self.T, self.X, self.U = np.zeros(rows), np.zeros((rows, 3)), np.zeros(rows)
        self.XR, self.E, self.m = np.zeros(rows), np.zeros(rows), np.zeros(5)
        self.vec = [np.ascontiguousarray(a, dtype=float) for a in (
            X0, PAPER_PLANT.as_array(), PAPER_PLANT.as_array(), gains_of(controller),
            SineReference().as_array())]
        self.ptrs = [a.ctypes.data_as(_dptr) for a in self.vec]
        self.logs = [a.ctypes.data_as(_dptr) for a in (self.T, self.X, self.U, self.XR, self.E)]
        self.rows = ctypes.c_long(0)
        self.mp = self.m.ctypes.data_as(_dptr)

    def prepare(self) -> None:
        """Touch the log arrays (untimed): while the other loops of an interleaved round
        run, the VM may reclaim their idle pages, and refaulting them inside the timed call
        added up to ~4 ms to some runs."""
        for a in (self.T, self.X, self.U, self.XR, self.E):
            a.fill(0.0)

    def __call__(self) -> int:
        return self.fn(self.ctrl, REF_SINE, *self.ptrs, DT, self.n, self.hold, self.u_max,
                       *self.logs, ctypes.byref(self.rows), self.mp)

    def result(self):
        k = self.rows.value
        return self.X[:k].copy(), self.U[:k].copy(), self.m.copy()


def bind_sim(lib: ctypes.CDLL, name: str):
    fn = getattr(lib, name)
    fn.argtypes = SIM_ARGTYPES
    fn.restype = ctypes.c_int
    return fn


def whatif_includes(tmp: Path, w: WhatIf) -> list[Path]:
    """Include folders of a what-if build; writes its fused-kernel header if it has one."""
    inc = [ROOT / "generated", ROOT / "maglev_sym" / "csrc", HERE]
    if w.header:
        d = tmp / f"fused_{w.key}"
        d.mkdir(exist_ok=True)
        if not (d / "wi_stage_kernels.h").exists():
            fused.write_header(d / "wi_stage_kernels.h", prepare=w.header == "prepare")
        inc.append(d)
    return inc


def build_c_variants(tmp: Path) -> tuple[dict, dict]:
    """Hand-written and what-if shared libraries; returns ({key: fn}, {key: error})."""
    fns, errors = {}, {}
    hw = harness.compile_shared([HERE / "handwritten.c"], [HERE], tmp / "libhw.so")
    fns["hw"] = bind_sim(ctypes.CDLL(str(hw)), "hw_simulate")
    for w in WHATIF:
        if w.parent is not None and w.parent != "gen" and w.parent not in fns:
            errors[w.key] = f"needs what-if {w.parent}"
            continue
        if w.needs_shipped_stage and not shipped_stage_layout():
            errors[w.key] = "generated/ has no fused stage kernel maglev_k_stage_* (of the " \
                            "expected signature)"
            continue
        srcs = [HERE / "whatif.c"] + [HERE / f for f in w.extra_sources]
        try:
            so = harness.compile_shared(srcs, whatif_includes(tmp, w), tmp / f"libwhatif{w.key}.so",
                                        list(w.defines) + layout_defines())
            fns[w.key] = bind_sim(ctypes.CDLL(str(so)), "wi_simulate")
        except Exception as e:  # noqa: BLE001 -- the generated code changed shape: skip, say why
            errors[w.key] = " | ".join((str(e).strip().splitlines() or [repr(e)])[-6:])
    return fns, errors


# ---------------------------------------------------------------- measurements
#: extra modes checked for the hand-written loop: (label, hold, u_max)
HW_MODES = [("zero-order hold, 5 steps", 5, 0.0),
            ("voltage limit 12 V (the run stops early)", 0, 12.0)]


def verify_hw_modes(hw_fn, gen_fn) -> list:
    """The hand-written loop against the generated one in its other modes (ZOH, u_max)."""
    out = []
    for c in CONTROLLERS:
        for label, hold, u_max in HW_MODES:
            a, b = CLoop(gen_fn, c, hold=hold, u_max=u_max), CLoop(hw_fn, c, hold=hold, u_max=u_max)
            sa, sb = a(), b()
            Xa, Xb = a.result()[0], b.result()[0]
            dx = float(np.max(np.abs(Xa - Xb))) if Xa.shape == Xb.shape else math.inf
            out.append({"controller": c, "mode": label, "status": (sa, sb),
                        "rows": (len(Xa), len(Xb)), "t_stop": (a.m[4], b.m[4]), "dx": dx})
    return out


def verify_c(variants: dict, gen_fn) -> dict:
    """Max |dx|, |du| of every C variant against the generated C, both controllers."""
    out = {}
    for c in CONTROLLERS:
        ref = CLoop(gen_fn, c)
        s0 = ref()
        X0_, U0_, m0 = ref.result()
        for key, fn in variants.items():
            run = CLoop(fn, c)
            s = run()
            X, U, m = run.result()
            same_len = X.shape == X0_.shape
            out[(c, key)] = {
                "status": (s0, s), "rows": (len(X0_), len(X)),
                "dx": float(np.max(np.abs(X - X0_))) if same_len else math.inf,
                "du": float(np.max(np.abs(U - U0_))) if same_len else math.inf,
                "dmetrics": float(np.max(np.abs(m - m0) / np.maximum(1.0, np.abs(m0)))),
            }
    return out


def time_c(variants: dict, gen_fn, reps: int, warmup: int) -> dict:
    """Interleaved timing of the one-call C loops (and the Python API on top).

    Both controllers and all variants go round-robin in one loop, so a burst of
    background load hits them alike.
    """
    fns = {}
    for c in CONTROLLERS:
        fns[(c, "gen")] = CLoop(gen_fn, c)
        fns[(c, "api")] = lambda c=c: ms.simulate(controller=c, reference="sine", x0=X0,
                                                  t_final=T_FINAL, dt=DT, backend="c")
        for key, fn in variants.items():
            fns[(c, key)] = CLoop(fn, c)
    stats, values = harness.interleaved(fns, reps, warmup)
    res = dict(stats)
    for c in CONTROLLERS:
        X = fns[(c, "gen")].result()[0]
        api = values[(c, "api")].x
        res[(c, "api_dx")] = float(np.max(np.abs(api - X))) if api.shape == X.shape else math.inf
    return res


def time_python(lib, reps: int, warmup: int, cap: int) -> dict:
    """The Python-side alternatives; accuracy against the generated C trajectory."""
    from maglev_sym.codegen.render import build_casadi_function
    from maglev_sym.pysim import simulate_python

    names = ("ref_sine", "nested", "sliding", "plant_rhs")
    funcs = {k: build_casadi_function(specs()[k]) for k in names}
    funcs["layout"] = {k: layout(k) for k in names}
    P, R = PAPER_PLANT.as_array(), SineReference().as_array()
    res = {}
    for c in CONTROLLERS:
        G = gains_of(c)
        gen = CLoop(lib.raw.maglev_simulate, c)
        gen()
        Xc = gen.result()[0]

        def traj(X, Xc=Xc):
            return float(np.max(np.abs(X - Xc))) if X.shape == Xc.shape else math.inf

        fixed = {
            "ctypes": lambda c=c, G=G: loops.rk4_loop(loops.ctypes_stage(lib, c, P, G, R), X0,
                                                      DT, N_STEPS),
            "casadi": lambda c=c, G=G: loops.rk4_loop(loops.casadi_stage(funcs, c, P, G, R), X0,
                                                      DT, N_STEPS),
            "casadi_buffer": lambda c=c, G=G: loops.rk4_loop(
                loops.casadi_buffer_stage(funcs, c, P, G, R), X0, DT, N_STEPS),
            "lambdified": lambda c=c, G=G: simulate_python(c, "sine", X0, P, P, G, R, DT,
                                                           N_STEPS)[:3:2],
        }
        for key, fn in fixed.items():
            log(f"  {c}: {key}")
            st, (status, X) = harness.repeat(fn, reps, warmup)
            res[(c, key)] = {"stats": st, "status": status, "dx": traj(X), "completed": status == 0}
        adaptive = {
            "rk45": lambda c=c, G=G: loops.solve_ivp_run(c, X0, P, G, R, T_FINAL, "RK45", RTOL,
                                                         ATOL, cap),
            "lsoda": lambda c=c, G=G: loops.solve_ivp_run(c, X0, P, G, R, T_FINAL, "LSODA", RTOL,
                                                          ATOL, cap),
            "control": lambda c=c, G=G: loops.control_run(c, X0, P, G, R, T_FINAL, DT, RTOL, ATOL,
                                                          cap),
        }
        for key, fn in adaptive.items():
            log(f"  {c}: {key}")
            st, out = harness.repeat(fn, reps, warmup)
            d = float(np.max(np.abs(out["final"] - Xc[-1]))) if out["completed"] else math.nan
            res[(c, key)] = {"stats": st, "dfinal": d, **out}
    return res


def _census(f, params: set) -> dict:
    import casadi as ca

    names = {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}
    dep, ops, param_only, kinds = {}, 0, 0, {}
    for k in range(f.n_instructions()):
        op = names[f.instruction_id(k)]
        i_in, i_out = f.instruction_input(k), f.instruction_output(k)
        if op == "OUTPUT":
            continue
        if op == "INPUT":
            dep[i_out[0]] = i_in[0] not in params
            continue
        if op == "CONST":
            dep[i_out[0]] = False
            continue
        d = any(dep.get(j, True) for j in i_in)
        dep[i_out[0]] = d
        ops += 1
        param_only += not d
        kinds[op] = kinds.get(op, 0) + 1
    return {"ops": ops, "param_only": param_only, "kinds": kinds}


def kernel_census() -> dict:
    """Operations of the CasADi algorithms behind the generated (and what-if) kernels.

    ``param_only`` counts operations whose inputs are only the plant parameters, gains
    and reference parameters (the same at every call of a run).
    """
    from maglev_sym.codegen.render import build_casadi_function

    out = {}
    for spec in specs().values():
        if spec.name not in ("nested", "sliding", "plant_rhs", "ref_sine") and \
                not spec.name.startswith("stage_"):
            continue
        params = {i for i, a in enumerate(spec.args)
                  if a in ("plant", "plant_ctrl", "nested", "sliding", "sine", "umax")}
        out[spec.name] = _census(build_casadi_function(spec), params)
    for c in CONTROLLERS:
        out[f"stage_{c} (what-if E, F)"] = _census(fused.stage_function(c), {2, 3, 4, 5})
        _, stage = fused.prepared_functions(c)
        out[f"stage_{c} (what-if G, after hoisting)"] = _census(stage, {2, 3, 4, 5, 6})
    return out


# ---------------------------------------------------------------- callgrind
def _libm(n: str, ob: str) -> bool:
    return "libm" in (ob or "")


def _fminmax(n: str, ob: str) -> bool:
    return _libm(n, ob) and ("fmin" in n or "fmax" in n)


def _trig(n: str, ob: str) -> bool:
    return _libm(n, ob) and not _fminmax(n, ob)


def _prefix(*names):
    return lambda n, ob: n.startswith(names)


def _in_driver(ob: str) -> bool:
    return os.path.basename(ob or "").startswith("cg_")


def _sim(n: str, ob: str) -> bool:
    """maglev_sim.c: maglev_simulate and the driver binary's other non-generated functions."""
    return n.startswith("maglev_simulate") or (
        _in_driver(ob) and not n.startswith(("maglev_", "hw_", "wi_", "main")))


#: function groups of a profile: (label, match(name, object)); the first match wins
GROUPS_SHIPPED = [
    ("libm sin/cos/sincos", _trig),
    ("libm fmin/fmax", _fminmax),
    ("simulator (maglev_sim.c)", _sim),
    ("generated fused stage (maglev_stage_*: checks + kernel)",
     _prefix("maglev_stage_", "maglev_k_stage_")),
    ("generated controller (maglev_nested/_sliding: checks + kernel)",
     _prefix("maglev_nested", "maglev_sliding", "maglev_k_nested", "maglev_k_sliding")),
    ("generated plant (maglev_plant_rhs: checks + kernel)",
     _prefix("maglev_plant_rhs", "maglev_k_plant_rhs")),
    ("generated reference (maglev_ref_sine: checks + kernel)",
     _prefix("maglev_ref_sine", "maglev_k_ref_sine")),
    ("generated input checks (not inlined)",
     _prefix("maglev_all_", "maglev_valid_", "maglev_gap_ok")),
    ("generated, other functions", _prefix("maglev_")),
    ("hand-written loop (handwritten.c)", _prefix("hw_")),
    ("what-if loop (whatif.c)", _prefix("wi_")),
]
GROUPS_ATTRIB = [
    ("libm sin/cos/sincos", _trig),
    ("libm fmin/fmax", _fminmax),
    ("simulator (maglev_sim.c)", _sim),
    ("generated kernels maglev_k_* (the printed CasADi algorithm)", _prefix("maglev_k_")),
    ("generated input/output checks (maglev_all_finite, _all_positive, _valid_*, _gap_ok)",
     _prefix("maglev_all_", "maglev_valid_", "maglev_gap_ok")),
    ("generated wrappers (NULL checks, the abs(p) check, copy-out)", _prefix("maglev_")),
]
CHECKS_GROUP = GROUPS_ATTRIB[3][0]


def per_unit(prof, base, units: int, groups) -> dict:
    """Self Ir per unit in each group, and libm calls per unit."""
    out = {g: 0.0 for g, _ in groups}
    other = 0.0
    objects = {**base.objects, **prof.objects}
    for name, ir in prof.self_ir.items():
        d = (ir - base.self_ir.get(name, 0)) / units
        for g, match in groups:
            if match(name, objects.get(name)):
                out[g] += d
                break
        else:
            other += d
    out["other (start-up differences)"] = other
    calls, api = {}, {}
    for name in set(prof.calls) | set(base.calls):
        n = (prof.calls.get(name, 0) - base.calls.get(name, 0)) / units
        if abs(n) < 0.01:  # e.g. the one-off lazy binding of the 0-step baseline
            continue
        if _libm(name, objects.get(name)):
            calls[name] = n
        elif name.startswith("maglev_") and not name.startswith("maglev_simulate"):
            api[name] = n  # generated functions that were called, not inlined
    return {"groups": out, "calls": calls, "api": api, "total": (prof.total - base.total) / units}


def run_callgrind(tmp: Path, whatif_ok: list[str]) -> dict:
    """Instruction counts: per controller evaluation and per RK4 step."""
    cc = find_compiler()
    flags = list(STRICT_FLAGS)
    drivers = {"A": callgrind.build_driver(cc, flags, tmp / "cg_A", ROOT)}
    drivers["attrib"] = callgrind.build_driver(cc, flags, tmp / "cg_attrib", ROOT, ["-fno-inline"])
    for w in WHATIF:
        if w.key not in whatif_ok:
            continue
        extra = [f"-D{d}" for d in list(w.defines) + layout_defines()] + ["-DCG_WHATIF"]
        drivers[w.key] = build_whatif_driver(cc, flags, tmp / f"cg_{w.key}", extra,
                                             whatif_includes(tmp, w), w.extra_sources)
    jobs = {}
    n_eval = 4 * N_STEPS
    for c in CONTROLLERS:
        jobs[("step", c, "gen", 0)] = (drivers["A"], ["gen", "sim", c, "0"])
        jobs[("step", c, "gen", N_STEPS)] = (drivers["A"], ["gen", "sim", c, str(N_STEPS)])
        jobs[("step", c, "hw", 0)] = (drivers["A"], ["hw", "sim", c, "0"])
        jobs[("step", c, "hw", N_STEPS)] = (drivers["A"], ["hw", "sim", c, str(N_STEPS)])
        jobs[("step", c, "attrib", 0)] = (drivers["attrib"], ["gen", "sim", c, "0"])
        jobs[("step", c, "attrib", N_STEPS)] = (drivers["attrib"], ["gen", "sim", c, str(N_STEPS)])
        for w in WHATIF:
            if w.key in drivers:
                jobs[("step", c, w.key, 0)] = (drivers[w.key], ["wi", "sim", c, "0"])
                jobs[("step", c, w.key, N_STEPS)] = (drivers[w.key],
                                                     ["wi", "sim", c, str(N_STEPS)])
        jobs[("eval", c, "none")] = (drivers["A"], ["gen", "none", c, str(n_eval)])
        jobs[("eval", c, "gen")] = (drivers["A"], ["gen", "ctrl", c, str(n_eval)])
        jobs[("eval", c, "hw")] = (drivers["A"], ["hw", "ctrl", c, str(n_eval)])
        jobs[("eval", c, "attrib_none")] = (drivers["attrib"], ["gen", "none", c, str(n_eval)])
        jobs[("eval", c, "attrib")] = (drivers["attrib"], ["gen", "ctrl", c, str(n_eval)])
    workdirs = {}
    for i, key in enumerate(jobs):
        workdirs[key] = tmp / f"cgrun{i}"
        workdirs[key].mkdir()
    with ThreadPoolExecutor(max_workers=2) as ex:  # instruction counts do not depend on load
        futs = {k: ex.submit(callgrind.run_profile, d, a, workdirs[k]) for k, (d, a) in jobs.items()}
        profs = {k: f.result() for k, f in futs.items()}
    out = {"step": {}, "eval": {}, "n_eval": n_eval}
    for c in CONTROLLERS:
        for impl in ["gen", "hw", "attrib"] + [w.key for w in WHATIF if w.key in drivers]:
            groups = GROUPS_ATTRIB if impl == "attrib" else GROUPS_SHIPPED
            out["step"][(c, impl)] = per_unit(profs[("step", c, impl, N_STEPS)],
                                              profs[("step", c, impl, 0)], N_STEPS, groups)
            out["step"][(c, impl)]["status"] = profs[("step", c, impl, N_STEPS)].status
        for impl, base in (("gen", "none"), ("hw", "none"), ("attrib", "attrib_none")):
            groups = GROUPS_ATTRIB if impl == "attrib" else GROUPS_SHIPPED
            out["eval"][(c, impl)] = per_unit(profs[("eval", c, impl)], profs[("eval", c, base)],
                                              n_eval, groups)
    return out


def build_whatif_driver(cc: str, flags: list[str], out: Path, extra: list[str],
                        includes: list[Path], extra_sources: tuple = ()) -> Path:
    csrc = ROOT / "maglev_sym" / "csrc"
    srcs = [HERE / "cg_driver.c", HERE / "handwritten.c", HERE / "whatif.c",
            *[HERE / f for f in extra_sources], csrc / "maglev_sim.c"]
    cmd = [cc, *flags, *extra, *[f"-I{d}" for d in includes], *map(str, srcs), "-o", str(out),
           "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"what-if driver build failed:\n{' '.join(cmd)}\n{proc.stderr}")
    return out


# ---------------------------------------------------------------- batch throughput
def batch_inputs(controller: str, n: int, seed: int = 20260101):
    """n well-posed initial states near the equilibria of x1 in [0.3, 0.5] rad."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.3, 0.5, n)
    x0 = np.column_stack([a, rng.uniform(-0.05, 0.05, n),
                          [equilibrium_current(v) for v in a] * rng.uniform(0.98, 1.02, n)])
    g = gains_of(controller)
    return {"x0": np.ascontiguousarray(x0),
            "plant": np.ascontiguousarray(np.tile(PAPER_PLANT.as_array(), (n, 1))),
            "gains": np.ascontiguousarray(np.tile(g, (n, 1))),
            "refp": np.ascontiguousarray(np.tile(SineReference().as_array(), (n, 1))),
            "metrics": np.zeros((n, 5)), "status": np.zeros(n, dtype=np.intc)}


def run_batch(raw, controller: str, inp: dict, n_steps: int, threads: int) -> int:
    n = len(inp["x0"])
    bounds = np.linspace(0, n, threads + 1).astype(int)

    def work(a: int, b: int):
        p = {k: inp[k][a:].ctypes.data_as(_dptr) for k in ("x0", "plant", "gains", "refp",
                                                          "metrics")}
        raw.maglev_simulate_batch(b - a, CTRL_ID[controller], REF_SINE, p["x0"], p["plant"],
                                  p["plant"], p["gains"], p["refp"], DT, n_steps, 0, 0.0,
                                  p["metrics"], inp["status"][a:].ctypes.data_as(_iptr))

    ts = [threading.Thread(target=work, args=(int(bounds[i]), int(bounds[i + 1])))
          for i in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return int(np.count_nonzero(inp["status"] == 0))


def time_batch(lib, n: int, horizon: float, reps: int, warmup: int) -> dict:
    """1 and 2 threads, interleaved; wall time and process CPU time of each run."""
    n_steps = int(round(horizon / DT))
    out = {}
    for c in CONTROLLERS:
        inp = batch_inputs(c, n)
        res = {th: {"stats": Stats(), "cpu": [], "completed": 0} for th in (1, 2)}
        for rep in range(warmup + reps):
            for th in (1, 2):
                c0, t0 = time.process_time(), time.perf_counter()
                ok = run_batch(lib.raw, c, inp, n_steps, th)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                if rep >= warmup:
                    res[th]["stats"].samples.append(wall)
                    res[th]["cpu"].append(cpu / wall)
                    res[th]["completed"] = ok
        for th in (1, 2):
            out[(c, th)] = res[th]
    return out


# ---------------------------------------------------------------- start-up costs
PROBE = """
import json, time
t0 = time.perf_counter()
import maglev_sym
t1 = time.perf_counter()
from maglev_sym.bindings import load_library
lib = load_library()
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "load": t2 - t1}))
"""


def time_startup(reps: int, warmup: int) -> dict:
    py = sys.executable
    res = {}
    tmp_root = Path(tempfile.mkdtemp(prefix="maglev_bench_startup_"))
    try:
        outs = []

        def codegen():
            d = Path(tempfile.mkdtemp(dir=tmp_root))
            t0 = time.perf_counter()
            subprocess.run([py, "-m", "maglev_sym", "codegen", "--out", str(d)], cwd=ROOT,
                           check=True, capture_output=True)
            outs.append(d)
            return time.perf_counter() - t0

        st, _ = harness.repeat(codegen, reps, warmup)
        res["codegen"] = st
        gen = ROOT / "generated"
        names = sorted(p.name for p in gen.iterdir() if p.is_file())
        res["codegen_identical"] = all(
            (outs[-1] / nm).exists() and filecmp.cmp(gen / nm, outs[-1] / nm, shallow=False)
            for nm in names)

        res["python"] = harness.repeat(lambda: subprocess.run([py, "-c", "pass"], check=True),
                                       reps, warmup)[0]

        def probe(build_dir: Path):
            env = dict(os.environ, MAGLEV_SYM_BUILD_DIR=str(build_dir))
            t0 = time.perf_counter()
            p = subprocess.run([py, "-c", PROBE], cwd=ROOT, env=env, check=True,
                               capture_output=True, text=True)
            wall = time.perf_counter() - t0
            return dict(json.loads(p.stdout.strip().splitlines()[-1]), wall=wall)

        warm_dir = tmp_root / "warm"
        warm_dir.mkdir()
        for kind in ("cold", "warm"):
            samples = []
            for i in range(warmup + reps):
                d = Path(tempfile.mkdtemp(dir=tmp_root)) if kind == "cold" else warm_dir
                r = probe(d)
                if i >= warmup:
                    samples.append(r)
            res[kind] = {k: Stats([s[k] for s in samples]) for k in ("import", "load", "wall")}
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return res


# ---------------------------------------------------------------- report
def mm(st: Stats) -> str:
    return f"{fmt_time(st.median)} ({fmt_time(st.min)} – {fmt_time(st.max)})"


def ratio(a: float, b: float) -> str:
    r = a / b
    return f"{r:.3g}×" if r >= 0.01 else f"{r:.2g}×"


def e(x: float) -> str:
    if x != x:
        return "n/a"
    return "0 (bitwise)" if x == 0 else f"{x:.1e}"


def write_report(path: Path, ctx: dict) -> str:
    L = []
    a = ctx["args"]
    L.append("# Benchmarks\n")
    L.append("Generated by `make bench` (`.venv/bin/python benchmarks/run.py"
             + (" " + " ".join(ctx["argv"]) if ctx["argv"] else "") + "`) on "
             f"{ctx['date']}; the whole run took {ctx['elapsed']:.0f} s.  Every number "
             "below is measured by that run; nothing is copied by hand.\n")
    if a.quick:
        L.append("**QUICK MODE (`--quick`): fewer repetitions and a smaller batch; for "
                 "development only.**\n")
    L.append("Wall times are the **median** of the repetitions after warm-up, with the "
             "min – max range; ratios are medians divided by the median of the generated-C "
             "simulation of the same controller.  The machine has 2 cores and other jobs "
             f"(tests of other engineers) may run at the same time: load average "
             f"{ctx['load_start']} at the start, {ctx['load_end']} at the end (1, 5, 15 min).  "
             "Times are therefore noisy; the instruction counts (callgrind) are not, and are "
             "the numbers to compare generated against hand-written C.\n")
    L.append("## Machine\n")
    L.append("| | |\n|---|---|")
    for k, v in ctx["machine"].items():
        L.append(f"| {k} | {v} |")
    L.append("")
    L.append("## Workload\n")
    L.append(f"The paper's sinusoid experiment from a well-posed initial state: x0 = (0.4 rad, "
             f"0 rad/s, {X0[2]:.6f} A) (the equilibrium current at 0.4 rad, "
             "`maglev_sym.experiments.equilibrium_current`), reference x1* = 0.4 + 0.1 "
             "sin(πt/4), the paper's plant parameters and gains (nested: K = 1, α = 3, β = 1.5, "
             "ω = 1; sliding: W = 20, λ1 = 36, λ2 = 24), "
             f"{T_FINAL:g} s at dt = {DT * 1e3:g} ms: {N_STEPS:,} classic RK4 steps, "
             f"{4 * N_STEPS:,} controller evaluations (the controller at every stage), "
             "states, inputs, reference and energy logged at every step.  Repetitions: "
             f"{a.c_reps} interleaved for the one-call C loops ({a.c_warmup} warm-up rounds), "
             f"{a.reps} for everything else (after {a.warmup} warm-up run).\n")

    # ---- main table
    L.append("## Closed-loop simulation, 10 s\n")
    L.append("Agreement: largest |x − x_C| over the whole trajectory (fixed-step RK4 methods) "
             "or over the final state (adaptive solvers), against the generated-C run.\n")
    for c in CONTROLLERS:
        L.append(f"### {c} controller\n")
        L.append("| # | method | wall time, median (min – max) | ratio to generated C | "
                 "agreement | notes |")
        L.append("|---|---|---|---|---|---|")
        base = ctx["c_times"][(c, "gen")].median
        for num, label, st, agree, note in table_rows(ctx, c):
            rt = "—" if note.startswith("**did not finish**") else ratio(st.median, base)
            L.append(f"| {num} | {label} | {mm(st)} | {rt} | {agree} | {note} |")
        L.append("")

    vm = ctx["verify_modes"]
    L.append("The hand-written loop also matches the generated one in its other modes: "
             + "; ".join(f"{v['controller']}, {v['mode']}: status {v['status'][0]} / "
                         f"{v['status'][1]}, {v['rows'][0]:,} / {v['rows'][1]:,} rows, "
                         f"t_stop {v['t_stop'][0]:.4g} / {v['t_stop'][1]:.4g} s, max abs(Δx) "
                         f"{e(v['dx'])}" for v in vm) + ".\n")

    # ---- callgrind
    cg = ctx.get("cg")
    if cg:
        L += callgrind_section(ctx)
    else:
        L.append("## Instruction counts\n\nSkipped: " + ctx.get("cg_skip", "valgrind not found")
                 + "\n")

    # ---- batch
    b = ctx["batch"]
    L.append("## Batch throughput (maglev_simulate_batch)\n")
    L.append(f"{a.batch_n:,} simulations with different initial states (x1(0) uniform in "
             "[0.3, 0.5] rad, x2(0) in [−0.05, 0.05] rad/s, x3(0) the equilibrium current of "
             "x1(0) times a factor in [0.98, 1.02]), sine reference, through the vectorized C "
             "entry point `maglev_simulate_batch` (no logs, metrics only).  **Each simulation "
             f"is shortened to {a.batch_horizon:g} s ({int(round(a.batch_horizon / DT)):,} RK4 "
             "steps)** to keep `make bench` short.  2 threads = two Python threads, each "
             "calling `maglev_simulate_batch` on half of the runs (ctypes releases the GIL).\n")
    L.append("Parallel efficiency = (1-thread median) / (2 × 2-thread median).  CPU / wall = "
             "the process's CPU time over the wall time of a run (median): 2.0 would mean both "
             "threads had a core to themselves the whole time; less means they shared the "
             "cores with other jobs.  The 1- and 2-thread runs are interleaved.\n")
    L.append("| controller | threads | wall time, median (min – max) | simulations / s | "
             "RK4 steps / s | parallel efficiency | CPU / wall | completed runs |")
    L.append("|---|---|---|---|---|---|---|---|")
    nsteps_b = int(round(a.batch_horizon / DT))
    for c in CONTROLLERS:
        t1 = b[(c, 1)]["stats"].median
        for th in (1, 2):
            r = b[(c, th)]
            sps = a.batch_n / r["stats"].median
            eff = "—" if th == 1 else f"{t1 / r['stats'].median / th:.0%}"
            util = statistics.median(r["cpu"])
            L.append(f"| {c} | {th} | {mm(r['stats'])} | {sps:,.0f} | {sps * nsteps_b:,.3g} | "
                     f"{eff} | {util:.2f} | {r['completed']:,} / {a.batch_n:,} |")
    L.append("")
    busy = [c for c in CONTROLLERS if statistics.median(b[(c, 2)]["cpu"]) < 1.6]
    if busy:
        L.append(f"In this run the 2-thread runs ({' and '.join(busy)}) got on average less than "
                 "1.6 cores (CPU / wall): the second core was mostly taken by other jobs, so "
                 "their parallel efficiency measures the machine's load, not the code.  "
                 "`maglev_simulate_batch` shares nothing between runs (no global state), so on "
                 "an idle machine the two halves run independently.\n")

    # ---- start-up
    s = ctx["startup"]
    L.append("## Start-up costs (fresh subprocesses)\n")
    L.append("| what | wall time, median (min – max) |")
    L.append("|---|---|")
    L.append(f"| `make codegen` = `python -m maglev_sym codegen --out <tmpdir>` (whole process) | "
             f"{mm(s['codegen'])} |")
    L.append(f"| bare interpreter `python -c pass` (for reference) | {mm(s['python'])} |")
    L.append(f"| `import maglev_sym` (in the process) | {mm(s['warm']['import'])} |")
    L.append("| `load_library()`, warm: library already built in the cache (hash hit) | "
             f"{mm(s['warm']['load'])} |")
    L.append("| `load_library()`, cold: empty `MAGLEV_SYM_BUILD_DIR`, compiles maglev.c + "
             f"maglev_sim.c | {mm(s['cold']['load'])} |")
    L.append(f"| whole process: import + warm load | {mm(s['warm']['wall'])} |")
    L.append(f"| whole process: import + cold build + load | {mm(s['cold']['wall'])} |")
    L.append("")
    L.append("The codegen output of the timed runs is "
             + ("byte-identical to `generated/`." if s["codegen_identical"] else
                "**not** identical to `generated/` (generated/ is stale or the tools differ).")
             + "  Python bytecode caches were warm (a fresh clone compiles maglev_sym's own "
             "`.py` files once on first import).\n")

    L += analysis_section(ctx)
    text = "\n".join(L).rstrip() + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return text


def table_rows(ctx: dict, c: str):
    """(number, label, stats, agreement, note) rows of the main table for controller c."""
    ct_, ver, py = ctx["c_times"], ctx["verify"], ctx["py"]
    rows = [("1", GEN, ct_[(c, "gen")], "reference", "")]
    rows.append(("1b", "generated C through the Python API `maglev_sym.simulate(backend='c')`",
                 ct_[(c, "api")], e(ct_[(c, "api_dx")]), "allocates logs, computes metrics"))
    rows.append(("2", HW, ct_[(c, "hw")], e(ver[(c, "hw")]["dx"]),
                 "benchmarks/handwritten.c: same formulas, RK4, checks"))
    labels = {
        "ctypes": ("3", "Python RK4 loop, generated C through ctypes at every stage "
                   "(maglev_ref_sine, maglev_" + c + ", maglev_plant_rhs; preallocated ctypes "
                   "buffers)", "120,000 ctypes calls"),
        "casadi": ("4", "Python RK4 loop, casadi.Function of the same expressions "
                   "(`build_casadi_function`), called on DM", "120,000 Function calls"),
        "casadi_buffer": ("4b", "same, through `casadi.Function.buffer()` (no DM conversion)",
                          "fastest casadi call from Python"),
        "lambdified": ("5", "Python RK4 loop on SymPy-lambdified expressions "
                       "(`maglev_sym.pysim.simulate_python`, math module)",
                       "the project's Python twin"),
        "rk45": ("6", f"scipy solve_ivp RK45, rtol {RTOL:g}, atol {ATOL:g}, lambdified RHS", ""),
        "lsoda": ("6b", f"scipy solve_ivp LSODA, rtol {RTOL:g}, atol {ATOL:g}, lambdified RHS",
                  ""),
        "control": ("7", "python-control: plant and controller `ct.nlsys`, `ct.interconnect`, "
                    f"`ct.input_output_response` (RK45, rtol {RTOL:g}, atol {ATOL:g}, outputs "
                    f"at the {N_STEPS + 1:,} step times)", ""),
    }
    cap = ctx["args"].cap
    for key, (num, label, note) in labels.items():
        r = py[(c, key)]
        if key in ("rk45", "lsoda", "control"):
            if r["completed"]:
                agree = e(r["dfinal"]) + " (final state)"
                note = f"{r['nfev']:,} RHS evaluations"
            else:
                agree = "n/a"
                note = (f"**did not finish**: after the cap of {cap:,} RHS evaluations it had "
                        f"reached t = {r['t_reached']:.3g} s of {T_FINAL:g} s; the sign() of "
                        "the sliding mode makes the adaptive step size collapse once the "
                        "trajectory reaches the sliding surface (time = until the cap)")
        else:
            agree = e(r["dx"]) if r["completed"] else f"stopped, status {r['status']}"
        rows.append((num, label, r["stats"], agree, note))
    return rows


def callgrind_section(ctx: dict) -> list[str]:
    cg = ctx["cg"]
    L = ["## Instruction counts (valgrind --tool=callgrind)\n"]
    L.append("`benchmarks/cg_driver.c`, compiled with the library's flags "
             f"(`{' '.join(STRICT_FLAGS)}`) and linked with generated/maglev.c, "
             "maglev_sym/csrc/maglev_sim.c and benchmarks/handwritten.c, runs the workload "
             "under callgrind.  Per RK4 step = (instructions of a run of "
             f"{N_STEPS:,} steps − those of a run of 0 steps) / {N_STEPS:,}; per controller "
             f"evaluation = (instructions of {cg['n_eval']:,} calls − the same loop without "
             f"the call) / {cg['n_eval']:,}.  Start-up, dynamic linking and set-up cancel.  "
             "Counts are exact and repeatable.\n")
    L.append("### Per controller evaluation (same API and checks)\n")
    L.append("The generated `maglev_nested` / `maglev_sliding` against a hand-written function "
             "with the same contract (`hw_nested` / `hw_sliding` in handwritten.c: stateless, "
             "parameter vectors checked and combined at every call, NULL / finite / gap / |p| / "
             "overflow checks).\n")
    L.append("| controller | generated (Ir / evaluation) | hand-written (Ir / evaluation) | "
             "generated / hand-written | libm calls / evaluation, generated | "
             "libm calls / evaluation, hand-written |")
    L.append("|---|---|---|---|---|---|")
    for c in CONTROLLERS:
        g, h = cg["eval"][(c, "gen")], cg["eval"][(c, "hw")]
        L.append(f"| {c} | {g['total']:.0f} | {h['total']:.0f} | {g['total'] / h['total']:.2f} | "
                 f"{calls_str(g['calls'])} | {calls_str(h['calls'])} |")
    L.append("")
    L.append("### Per RK4 step (whole closed loop), and prototypes of generator changes\n")
    L.append("The what-if builds (`benchmarks/whatif.c`, kernels of E and F printed by "
             "`benchmarks/fused.py` with the project's own `print_kernel`) each prototype one "
             "generator change on top of their parent, on the unmodified generated/maglev.c.  "
             "*saved* = instructions per step saved against the parent; wall time = median of "
             f"the {ctx['args'].c_reps} interleaved repetitions of the main table; max |Δx| = "
             "largest state difference to the generated-C trajectory (both controllers).\n")
    L.append("| variant | parent | nested: Ir / step | saved | Ir × hand-written | wall time | "
             "wall × hand-written | sliding: Ir / step | saved | Ir × hand-written | wall time "
             "| wall × hand-written | max abs(Δx) |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    parents = {w.key: w.parent for w in WHATIF}
    ct_, ver = ctx["c_times"], ctx["verify"]
    for impl, label in step_variants(ctx):
        cells = [parents.get(impl) or "—"]
        for c in CONTROLLERS:
            s_, h = cg["step"][(c, impl)], cg["step"][(c, "hw")]
            par = parents.get(impl)
            d = (f"{cg['step'][(c, par)]['total'] - s_['total']:.0f}"
                 if par and (c, par) in cg["step"] else "")
            w_ = ct_.get((c, impl))
            cells += [f"{s_['total']:.0f}", d, f"{s_['total'] / h['total']:.2f}",
                      fmt_time(w_.median) if w_ else "n/a",
                      f"{w_.median / ct_[(c, 'hw')].median:.2f}" if w_ else "n/a"]
        dx = ("reference" if impl == "gen" else
              e(max(ver[(c, impl)]["dx"] for c in CONTROLLERS)))
        L.append(f"| {label} | {' | '.join(cells)} | {dx} |")
    L.append("")
    L.append("libm calls per RK4 step (nested): " + "; ".join(
        f"{label.split(':')[0]}: {calls_str(cg['step'][('nested', impl)]['calls'])}"
        for impl, label in step_variants(ctx)) + ".\n")
    L.append("### Where the instructions of one RK4 step go (nested controller)\n")
    L.append("Self instructions per step by function group (static helpers are inlined at "
             "-O2, so each public function's count includes its checks and its kernel).\n")
    gen, hw = cg["step"][("nested", "gen")], cg["step"][("nested", "hw")]
    L.append("| function group | generated C | hand-written C |")
    L.append("|---|---|---|")
    for g in gen["groups"]:
        a, b = gen["groups"][g], hw["groups"][g]
        if abs(a) >= 0.5 or abs(b) >= 0.5:
            L.append(f"| {g} | {a:.0f} | {b:.0f} |")
    L.append(f"| **total** | **{gen['total']:.0f}** | **{hw['total']:.0f}** |")
    L.append("")
    at = cg["step"][("nested", "attrib")]
    ate = cg["eval"][("nested", "attrib")]
    L.append("Attribution build (generated C compiled with `-O2 -fno-inline`, so the checks "
             "and the kernels are separate functions; the total is higher than the shipped "
             "build's because nothing is inlined and the air-gap check's sin(x1) is no longer "
             "merged with the kernel's sincos):\n")
    L.append("| function group | per RK4 step | per `maglev_nested` call |")
    L.append("|---|---|---|")
    for g in at["groups"]:
        if abs(at["groups"][g]) >= 0.5 or abs(ate["groups"].get(g, 0)) >= 0.5:
            L.append(f"| {g} | {at['groups'][g]:.0f} | {ate['groups'].get(g, 0):.0f} |")
    L.append(f"| **total** | **{at['total']:.0f}** | **{ate['total']:.0f}** |")
    L.append("")
    kc = ctx["census"]
    L.append("Operations of the CasADi algorithms printed as kernels (after `ca.cse`); "
             "*parameter-only* = operations whose inputs are only plant parameters, gains or "
             "reference parameters, i.e. the same at every call of a run:\n")
    L.append("| kernel | operations | parameter-only | sin / cos | divisions | fmin / fmax |")
    L.append("|---|---|---|---|---|---|")
    for name, d in kc.items():
        k = d["kinds"]
        kname = f"maglev_k_{name}" if not name.startswith("stage_") else f"wi_k_{name}"
        L.append(f"| {kname} | {d['ops']} | {d['param_only']} | "
                 f"{k.get('SIN', 0)} / {k.get('COS', 0)} | {k.get('DIV', 0)} | "
                 f"{k.get('FMIN', 0)} / {k.get('FMAX', 0)} |")
    L.append("")
    return L


def step_variants(ctx: dict):
    out = [("gen", "generated C (maglev_simulate, as shipped)")]
    for w in WHATIF:
        if ("nested", w.key) in ctx["cg"]["step"]:
            out.append((w.key, w.label))
    out.append(("hw", "hand-written C (hw_simulate)"))
    return out


def calls_str(calls: dict) -> str:
    if not calls:
        return "—"
    return ", ".join(f"{k} {v:.3g}" for k, v in sorted(calls.items(), key=lambda kv: -kv[1]))


def analysis_section(ctx: dict) -> list[str]:
    L = ["## Generated vs hand-written C: the gap, its causes, and what the generator should "
         "change\n"]
    ct_ = ctx["c_times"]
    cg = ctx.get("cg")
    for c in CONTROLLERS:
        r = ct_[(c, "gen")].median / ct_[(c, "hw")].median
        line = f"* {c}: wall time generated / hand-written = **{r:.2f}×**"
        if cg:
            sg, sh = cg["step"][(c, "gen")]["total"], cg["step"][(c, "hw")]["total"]
            line += f"; instructions per RK4 step {sg:.0f} / {sh:.0f} = **{sg / sh:.2f}×**"
        L.append(line + ".")
    within = all(ct_[(c, "gen")].median <= 1.2 * ct_[(c, "hw")].median for c in CONTROLLERS)
    L.append(f"\nThe generated simulation is {'within' if within else '**not** within'} 1.2× "
             "of the hand-written one.\n")
    if not cg:
        return L
    ev, st = cg["eval"], cg["step"]
    worst = max(ev[(c, "gen")]["total"] / ev[(c, "hw")]["total"] for c in CONTROLLERS)
    verdict = ("**Per controller evaluation the generated code is as good as hand-written**"
               if worst <= 1.1 else f"Per controller evaluation the generated code costs up to "
               f"{worst:.2f}× the hand-written one")
    L.append(verdict + " ("
             + "; ".join(f"{c}: {ev[(c, 'gen')]['total']:.0f} vs {ev[(c, 'hw')]['total']:.0f} "
                         "instructions" for c in CONTROLLERS)
             + ", same contract): the CasADi algorithm after `ca.cse` is compact, and GCC merges "
             "the air-gap check's sin(x1) with the kernel's sin and cos of x1 into one `sincos` "
             "call.  The gap is in how the closed loop *uses* the generated API.\n")
    g, h = st[("nested", "gen")], st[("nested", "hw")]
    gg, hg = g["groups"], h["groups"]
    trig = GROUPS_SHIPPED[0][0]
    at = st[("nested", "attrib")]["groups"][CHECKS_GROUP]
    api = ", ".join(f"`{k}` {v:.3g}" for k, v in sorted(g["api"].items(), key=lambda kv: -kv[1]))
    fused_in_tree = any(k.startswith("maglev_stage_") for k in g["api"])
    n_fm_gen = sum(v for k, v in g["calls"].items() if "fmin" in k or "fmax" in k)
    L.append(f"**This run's generated loop** (nested): per RK4 step `maglev_simulate` calls "
             f"{api or 'no generated function (all inlined)'}; {gg[trig]:.0f} of its "
             f"{g['total']:.0f} instructions are libm trigonometry (hand-written: "
             f"{hg[trig]:.0f}), libm calls {calls_str(g['calls'])} against "
             f"{calls_str(h['calls'])}; in the attribution build {at:.0f} of "
             f"{st[('nested', 'attrib')]['total']:.0f} instructions per step are the generated "
             "input/output check helpers.")
    if fused_in_tree:
        L.append("This tree's generator already emits fused stages `maglev_stage_*` (reference "
                 "as an input; controller, voltage limit and plant in one CasADi function) and "
                 "`maglev_sim.c` calls them, checked, at every stage.")
    if ("nested", "A") in st:
        L.append(f"What-if A rebuilds the loop structure `maglev_sim.c` had before fused stages "
                 "(the checked `maglev_ref_sine`, `maglev_<controller>`, `maglev_plant_rhs` "
                 "called at every stage from another translation unit, the zero-current monitor "
                 "taking two sines per call) on this tree's generated functions: "
                 f"{st[('nested', 'A')]['total']:.0f} instructions per step.")
    L.append("")

    def delta(key, c="nested"):
        w = {x.key: x for x in WHATIF}[key]
        if w.parent is None or (c, key) not in st or (c, w.parent) not in st:
            return None
        return st[(c, w.parent)]["total"] - st[(c, key)]["total"]

    def wall(key, c="nested"):
        return ct_[(c, key)].median / ct_[(c, "hw")].median if (c, key) in ct_ else math.nan

    def ir(key, c="nested"):
        return st[(c, key)]["total"] / st[(c, "hw")]["total"]

    def trig_calls(key):
        return sum(v for k, v in st[("nested", key)]["calls"].items()
                   if "fmin" not in k and "fmax" not in k)

    L.append("Causes, measured by the what-if builds (nested controller, instructions per RK4 "
             "step; each build changes one thing against its parent, see the table above):\n")
    items = []
    d_b = delta("B")
    if d_b is not None:
        n_fm = sum(v for k, v in st[("nested", "A")]["calls"].items()
                   if "fmin" in k or "fmax" in k)
        items.append(
            f"**fmin/fmax as libm calls**: {n_fm:.0f} calls per step in what-if A; printing "
            f"them as inline comparisons (what-if B) saves {d_b:.0f}."
            + ("  (This tree's printer already prints compare-selects, so A and B are the "
               "same.)" if n_fm == 0 else ""))
    d_c = delta("C")
    if d_c is not None:
        items.append(
            "**The parameter vectors are re-validated at every call**: every checked generated "
            "call tests all its inputs for finiteness and the plant parameters and gains for "
            "positivity and the gain condition, although they do not change during a run.  "
            f"Checking them once per run and calling the kernels directly (what-if C) saves "
            f"{d_c:.0f}.")
    d_d, d_e, d_f, d_g = delta("D"), delta("E"), delta("F"), delta("G")
    if d_e is not None:
        items.append(
            "**sin/cos recomputed by separately compiled functions**: with the reference, "
            "controller and plant kernels called one after the other (what-if C) a step makes "
            f"{trig_calls('C'):.0f} libm trigonometric calls (each kernel computes sin/cos of "
            "its own argument, the air-gap checks add theirs, the monitor takes two sines per "
            "call); one fused stage kernel from one CasADi function (what-if E, printed by the "
            f"project's own printer) makes {trig_calls('E'):.0f} "
            f"({calls_str(st[('nested', 'E')]['calls'])}) and saves {d_e:.0f}.")
    if d_f is not None:
        items.append(
            "**A function boundary on the RK4 dependency chain**: called as a function the "
            f"fused kernel runs at {wall('E'):.2f}× hand-written in wall time for "
            f"{ir('E'):.2f}× the instructions; inlined into the simulator loop (what-if F, "
            f"{d_f:.0f} instructions fewer) at {wall('F'):.2f}×.  Each stage needs the "
            "previous stage's derivative, so the loop is one long dependency chain, and "
            "passing a stage's inputs and outputs through memory across a call lengthens it "
            "(the likely cause; this VM has no hardware counters to confirm it).  Inlined, GCC "
            f"merges only some sin/cos pairs into sincos "
            f"({calls_str(st[('nested', 'F')]['calls'])}); F is faster all the same."
            + (f"  Inlining the three separate kernels instead (what-if D) gets about as far "
               f"({wall('D'):.2f}×), but only because GCC happens to merge the duplicated "
               "sin/cos calls after inlining." if d_d is not None else ""))
    if d_g is not None:
        kc = ctx["census"]
        items.append(
            f"**Parameter-only operations**: {kc['nested']['param_only']} of the "
            f"{kc['nested']['ops']} operations of the nested kernel (and "
            f"{kc['plant_rhs']['param_only']} of {kc['plant_rhs']['ops']} of the plant's) "
            "depend only on parameters; hoisting them with `ca.extract_parametric` into a "
            f"once-per-run prepare kernel (what-if G) saves {d_g:.0f}: G ends at "
            f"{st[('nested', 'G')]['total']:.0f} instructions per step ({ir('G'):.2f}× "
            f"hand-written; wall time {wall('G'):.2f}×, sliding {wall('G', 'sliding'):.2f}×).")
    d_h, d_i = delta("H"), delta("I")
    if d_h is not None:
        txt = ("**On this tree's own fused stage**: calling the generated kernel "
               "`maglev_k_stage_<controller>` unchecked with the parameters checked once per run "
               f"(what-if H) saves {d_h:.0f} against the shipped loop ({ir('H'):.2f}× "
               f"hand-written, wall {wall('H'):.2f}×)")
        if d_i is not None:
            txt += (f"; inlining it into the loop as well (what-if I) saves {d_i:.0f} more "
                    f"({ir('I'):.2f}×, wall {wall('I'):.2f}×; sliding {wall('I', 'sliding'):.2f}×)")
        items.append(txt + ".")
    if d_g is not None:
        kc = ctx["census"]
        items.append(
            "**What is left** is not in the instruction count, and this VM has no hardware "
            "counters to attribute it.  G's nested stage kernel has "
            f"{kc['stage_nested (what-if G, after hoisting)']['ops']} operations, "
            f"{kc['stage_nested (what-if G, after hoisting)']['kinds'].get('DIV', 0)} of them "
            "divisions, in the derived form (h and u as expanded rational functions of x3, "
            "sin x1, cos x1), where the hand-written code reuses the magnetic term "
            "α1 x3² / sin² x1 of F3 in h, p and u, which may give a shorter dependency chain.")
    L += [f"{n}. {t}" for n, t in enumerate(items, 1)]
    L.append("")
    L.append("### Recommended generator changes (for the lead; not implemented here)\n")
    recs = []
    if n_fm_gen == 0:
        recs.append("**Printer, `c_printer.py` (`OP_FMIN` / `OP_FMAX`)**: compare-selects "
                    "instead of libm `fmin` / `fmax`: *done in this tree* (the shipped loop "
                    "makes no fmin/fmax calls).")
    else:
        recs.append(
            "**Printer, `c_printer.py` (`OP_FMIN` / `OP_FMAX`)**: print `((a) < (b) ? (a) : "
            "(b))` and `((a) > (b) ? (a) : (b))` instead of libm `fmin` / `fmax` (operands are "
            "plain `wN` variables, so no double evaluation).  The only difference, fmin "
            "ignoring a NaN operand, cannot matter: inputs are checked finite, and a NaN "
            "produced inside the kernel then reaches the output check and becomes "
            "MAGLEV_ERR_OVERFLOW instead of being masked.  Measured: what-if B.")
    if fused_in_tree:
        recs.append(
            "**Fused stage, `spec.py` + `render.py` + `maglev_sim.c`**: *done in this tree* "
            f"(`maglev_stage_*`; the shipped loop makes {calls_str(g['calls'])} libm calls per "
            f"step, the hand-written one {calls_str(h['calls'])}).  Remaining: check the "
            "parameters once per run and let the compiler inline the stage into the RK4 loop, "
            "see 3.  Measured: what-ifs E, F (our fused kernel, which also takes the "
            "reference) and H, I (the tree's own).")
    else:
        recs.append(
            "**A fused stage kernel, `spec.py` + `render.py` (+ `maglev_sim.c`)**: for each "
            "(controller, reference) one kernel built as *one* CasADi function of the stage, "
            "so that `ca.cse` shares sin/cos x1 (and sin/cos(w t) if the reference is "
            "included); e.g. out = (u, p, x1*, sin x1, xdot1, xdot2, R x3 / L, L), the "
            "simulator clipping u and adding the input term xdot3 = u/L − R x3/L (the plant "
            "is control affine; this is the generated plant's own rounding) and giving sin x1 "
            "to the zero-current monitor (or deciding the sign change of sin x1 from "
            "floor(x1 / π), without any sine).  `benchmarks/fused.py` builds exactly this from "
            "the existing `to_casadi` and `print_kernel` (about 40 lines).  Measured: what-ifs "
            "E (called as a function) and F (inlined).")
    recs.append(
        "**Unchecked kernels + one parameter check, inlinable, `render.py` + `maglev_sim.c`**: "
        "emit the stage kernel (and the others) as documented unchecked functions in a header "
        "the simulator includes (e.g. `maglev_kernels.h` with `static` kernels, so that the "
        "compiler can inline them into the loop; GCC's `flatten` does it in the what-ifs), "
        "plus `maglev_check_<kind>(vec)` for plant / nested / sliding / bezier / sine "
        "returning the status the wrapper would return.  `maglev_sim.c` then checks "
        "plant_sim, plant_ctrl, gains and refp once per run and keeps only the per-state "
        "checks (finite state, air gap, |p| ≥ P_MIN, finite outputs).  The checked public API "
        "stays as it is.  Measured: what-ifs C, F"
        + (", H, I." if ("nested", "H") in st else "."))
    recs.append(
        "**Hoist parameter-only operations, `render.py`**: with `ca.extract_parametric` split "
        "each stage kernel into `..._prepare(parameter vectors) -> pre` (once per run) and "
        "the stage kernel taking `pre`.  Measured: what-if G.")
    recs.append(
        "Optional, unmeasured: give the controllers to the generator in a structured form "
        "(magnetic term, α1, α2 as named subexpressions) rather than after `sp.simplify`, so "
        "that the kernel has the hand-written shape; worth trying only after the others.")
    L += [f"{n}. {t}" for n, t in enumerate(recs, 1)]
    L.append("")
    return L


def summary_table(ctx: dict) -> str:
    """Short Markdown table for the README (nested and sliding medians, ratios)."""
    ct_, py = ctx["c_times"], ctx["py"]
    rows = [("generated C, one call (`maglev_simulate`)", "gen"), ("hand-written C", "hw"),
            ("Python loop + ctypes calls of the generated C", "ctypes"),
            ("Python loop + casadi.Function (DM)", "casadi"),
            ("Python loop + SymPy lambdify (math)", "lambdified"),
            ("scipy solve_ivp RK45, rtol 1e-8", "rk45"),
            ("scipy solve_ivp LSODA, rtol 1e-8", "lsoda"),
            ("python-control nlsys + input_output_response", "control")]
    out = ["| 10 s sine experiment (10,000 RK4 steps) | nested | × gen. C | sliding | × gen. C |",
           "|---|---|---|---|---|"]
    for label, key in rows:
        cells = []
        for c in CONTROLLERS:
            base = ct_[(c, "gen")].median
            if key in ("gen", "hw"):
                st, done = ct_[(c, key)], True
            else:
                st, done = py[(c, key)]["stats"], py[(c, key)]["completed"]
            if done:
                cells += [fmt_time(st.median), ratio(st.median, base)]
            else:
                cells += ["did not finish", "—"]
        out.append(f"| {label} | {' | '.join(cells)} |")
    if ctx.get("cg"):
        s = ctx["cg"]["step"]
        cells = []
        for c in CONTROLLERS:
            cells += [f"{s[(c, 'gen')]['total']:.0f} / {s[(c, 'hw')]['total']:.0f}",
                      f"{s[(c, 'gen')]['total'] / s[(c, 'hw')]['total']:.2f}"]
        out.append(f"| instructions per RK4 step, generated / hand-written | {' | '.join(cells)} |")
    b = ctx["batch"]
    a = ctx["args"]
    cells = []
    for c in CONTROLLERS:
        t1, t2 = b[(c, 1)]["stats"].median, b[(c, 2)]["stats"].median
        cells += [f"{a.batch_n / t1:,.0f} / {a.batch_n / t2:,.0f} sims/s",
                  f"eff. {t1 / t2 / 2:.0%}"]
    out.append(f"| batch, {a.batch_horizon:g} s runs, 1 / 2 threads | {' | '.join(cells)} |")
    return "\n".join(out)


# ---------------------------------------------------------------- main
def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "docs" / "BENCHMARKS.md"), help="report to write")
    p.add_argument("--reps", type=int, default=5, help="repetitions after warm-up (>= 5)")
    p.add_argument("--warmup", type=int, default=1)
    p.add_argument("--c-reps", type=int, default=31, help="interleaved repetitions, C loops")
    p.add_argument("--c-warmup", type=int, default=3)
    p.add_argument("--cap", type=int, default=20_000,
                   help="RHS evaluation budget of the adaptive solvers")
    p.add_argument("--batch-n", type=int, default=10_000)
    p.add_argument("--batch-horizon", type=float, default=1.0, help="s, per batch simulation")
    p.add_argument("--no-callgrind", action="store_true")
    p.add_argument("--quick", action="store_true", help="development: fewer repetitions")
    a = p.parse_args(argv)
    if a.quick:
        a.reps, a.c_reps, a.batch_n = 2, 5, 2000
    elif a.reps < 5:
        p.error("--reps must be >= 5 (use --quick for a development run)")
    return a


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse_args(argv)
    t_start = time.perf_counter()
    ctx = {"args": a, "argv": argv, "load_start": harness.load_average(),
           "date": datetime.datetime.now().strftime("%Y-%m-%d %H:%M")}
    log("== machine")
    ctx["machine"] = harness.machine_info()
    for k, v in ctx["machine"].items():
        log(f"  {k}: {v}")
    lib = load_library()
    gen_fn = lib.raw.maglev_simulate
    tmp = Path(tempfile.mkdtemp(prefix="maglev_bench_"))
    try:
        log("== building hand-written and what-if C")
        variants, errors = build_c_variants(tmp)
        for k, err in errors.items():
            log(f"  what-if {k} skipped: {err}")
        log("== verifying trajectories against the generated C")
        ctx["verify"] = verify_c(variants, gen_fn)
        bad = []
        for (c, k), v in ctx["verify"].items():
            log(f"  {c:8s} {k:3s} status {v['status']} rows {v['rows']} max|dx| {v['dx']:.2e} "
                f"max|du| {v['du']:.2e} metrics {v['dmetrics']:.1e}")
            if not (v["dx"] <= 1e-10 and v["status"][0] == v["status"][1] == 0):
                bad.append((c, k))
        ctx["verify_modes"] = verify_hw_modes(variants["hw"], gen_fn)
        for v in ctx["verify_modes"]:
            log(f"  {v['controller']:8s} hw, {v['mode']}: status {v['status']} rows {v['rows']} "
                f"max|dx| {v['dx']:.2e}")
            if not (v["dx"] <= 1e-10 and v["status"][0] == v["status"][1]):
                bad.append((v["controller"], v["mode"]))
        if bad:
            log(f"ERROR: these C variants do not reproduce the generated trajectory: {bad}")
            return 1
        log("== timing the one-call C loops (interleaved)")
        ctx["c_times"] = time_c(variants, gen_fn, a.c_reps, a.c_warmup)
        for (c, k), st in ctx["c_times"].items():
            log(f"  {c:8s} {k:6s} {mm(st) if isinstance(st, Stats) else st}")
        log("== timing the Python-side alternatives")
        ctx["py"] = time_python(lib, a.reps, a.warmup, a.cap)
        for (c, k), r in ctx["py"].items():
            log(f"  {c:8s} {k:14s} {mm(r['stats'])} completed={r['completed']}")
        ctx["census"] = kernel_census()
        if a.no_callgrind or not callgrind.available():
            ctx["cg_skip"] = "--no-callgrind" if a.no_callgrind else "valgrind not found"
        else:
            log("== callgrind")
            ctx["cg"] = run_callgrind(tmp, [k for k in variants if k != "hw"])
            for (c, k), v in ctx["cg"]["step"].items():
                log(f"  per step {c:8s} {k:7s} {v['total']:.0f}")
            for (c, k), v in ctx["cg"]["eval"].items():
                log(f"  per eval {c:8s} {k:7s} {v['total']:.0f}")
        log("== batch throughput")
        ctx["batch"] = time_batch(lib, a.batch_n, a.batch_horizon, a.reps, a.warmup)
        for (c, th), r in ctx["batch"].items():
            log(f"  {c:8s} {th} thread(s) {mm(r['stats'])} completed {r['completed']}")
        log("== start-up costs")
        ctx["startup"] = time_startup(a.reps, a.warmup)
        log(f"  codegen {mm(ctx['startup']['codegen'])}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ctx["load_end"] = harness.load_average()
    ctx["elapsed"] = time.perf_counter() - t_start
    summary = summary_table(ctx)
    text = write_report(Path(a.out), ctx)
    text = text.replace("## Machine\n", "## Summary\n\n" + summary + "\n\n## Machine\n", 1)
    Path(a.out).write_text(text, encoding="utf-8")
    log(f"== wrote {a.out} ({ctx['elapsed']:.0f} s)")
    log(summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
