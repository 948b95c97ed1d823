"""Test cases of the C harnesses, derived from the declarations (``harness_cases.h``).

The sanitizer driver is written once against the generated X-macro; what it cannot
know from the header -- which argument vectors are validated and how to violate each
declared constraint, which states are singular, which functions are fused stages and
which of their parts they must agree with -- is derived here from the declarations
(:class:`~maglev_sym.spec.vectors.Vector` constraints, the plant's gap and current,
the FunctionSpec checks and auxiliary outputs, the manifest's argument kinds) and
written as C tables into the build folder.  No plant number or gain rule is typed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from ..codegen.functions import function_specs
from ..codegen.kinds import arg_kinds
from ..codegen.limits import LIMITS_KEY, MIN_CURRENT, limits_vector
from ..references import TICK
from ..spec.vectors import REAL_MAX, REAL_MIN
from . import api

__all__ = ["Invalid", "Special", "StageRoles", "Adversarial", "invalid_vectors",
           "special_cases", "stage_roles", "model_mismatch", "adversarial_calls", "limit_elements",
           "write_cases_header", "MODEL_SPREAD"]

#: relative spread of the controller's model plant_ctrl around the plant (Vector.sample)
MODEL_SPREAD = 0.1
MODEL_SEED = 20261213


@dataclass(frozen=True)
class Invalid:
    """A value of a validated kind violating a declared constraint (a random one: only
    that constraint; a zero positive field may also break a relation that uses it)."""

    kind: str
    what: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Special:
    """``fn(nominal with arg[elem] = value)`` must return ``status``."""

    fn: str
    arg: int
    elem: int
    value: float
    status: str
    what: str


@dataclass(frozen=True)
class StageRoles:
    """A fused RK4 stage and the parts it must agree with (indices into its arguments)."""

    stage: str
    ctrl: str
    rhs: str
    plant_arg: int
    ctrl_plant_arg: int
    umax_arg: int
    ctrl_from: tuple[int, ...]  # for each controller argument, the stage's argument
    rhs_from: tuple[int, ...]  # for each plant_rhs argument, the stage's argument (-1: u)
    u_out: int
    xdot_out: tuple[int, ...]  # for each plant_rhs output, the stage's output
    low_gain_elem: int  # a plant field whose 1e-30 makes |p| < P_MIN (-1: none)


def _kinds():
    return arg_kinds(api.plant())


def _relation_fn(vec, c, precision: str):
    return vec.relation_fn(c, precision, "numpy")


def invalid_vectors(seed: int = MODEL_SEED, per_constraint: int = 2) -> list[Invalid]:
    """For every validated kind and every declared constraint: points violating it.

    Positivity constraints get ``0, -0, -1`` and the subnormal ``1e-310`` in that field,
    nonnegativity constraints (0 admissible) ``-1`` and ``-1e-30`` (a double subnormal
    would round to a valid float 0: the per-precision subnormals are tests/test_limited.py's);
    any other constraint gets random perturbations of the defaults that violate it in
    double and, after rounding to float, under the float tolerance too (so both variants
    must reject them).  The derived-constant bounds (``REAL_MIN``, ``REAL_MAX``) differ
    by precision and no float-representable point violates them in double: they are
    tested per variant by ``tests/test_c_contract.py``.
    """
    out = []
    rng = np.random.default_rng(seed)
    # the manifest's validated kinds, and the tick period of the *_ticks entry points
    todo = [(key, _kinds()[key].vector) for key, meta in api.vector_kinds().items()
            if meta["validated"]] + [(TICK.name, TICK)]
    for key, vec in todo:
        d = vec.defaults
        for ci, c in enumerate(vec.constraints):
            rel = c.relation
            sign = vec.sign_field(c)
            if sign is not None:  # positive: 0, -0, -1, subnormal; nonnegative (0 valid):
                kind, i = sign    # -1, and -1e-30 (negative and normal in both precisions)
                for v in ((0.0, -0.0, -1.0, 1e-310) if kind == "positive" else (-1.0, -1e-30)):
                    row = d.copy()
                    row[i] = v
                    out.append(Invalid(key, f"{key}.{vec.names[i]} = {v!r}", tuple(row)))
                continue
            if rel.free_symbols & {REAL_MIN, REAL_MAX}:
                continue
            ok_d, ok_f = _relation_fn(vec, c, "double"), _relation_fn(vec, c, "float")
            pos = np.array([f.positive for f in vec.fields])
            found = 0
            for _ in range(200):
                z = rng.standard_normal((256, len(d)))
                cand = np.where(pos, d * np.exp(z), d + np.maximum(np.abs(d), 1) * z)
                bad = [m for _, m in vec.violations(cand)]
                only = bad[ci] & ~np.any([b for j, b in enumerate(bad) if j != ci], axis=0)
                f32 = cand.astype(np.float32).astype(float)
                cols, cols32 = list(cand.T), list(f32.T)
                only &= ~np.asarray(ok_d(cols), dtype=bool) & ~np.asarray(ok_f(cols32), bool)
                for row in cand[only][:per_constraint - found]:
                    out.append(Invalid(key, f"{key} violates {rel}", tuple(row)))
                    found += 1
                if found >= per_constraint:
                    break
            if found == 0:
                raise RuntimeError(f"no point violating {rel} of {key} found")
    return out


def _gap_values(plant) -> tuple[int, list[float]]:
    """(state index, values) that put the plant's gap below its threshold."""
    free = sorted(plant.gap.free_symbols, key=plant.state_symbols.index)
    s = free[0]
    roots = sp.solveset(plant.gap.subs({o: plant.state[plant.state_symbols.index(o)].default
                                        for o in free[1:]}), s, sp.Interval(-sp.pi, sp.pi))
    vals = sorted(float(r) for r in roots)
    if not vals:
        raise RuntimeError(f"no zero of the gap {plant.gap} in [-pi, pi]")
    r0 = min(vals, key=abs)
    vals += [r0 + 0.1 * plant.gap_threshold.value]
    if 0.0 in vals:
        vals.append(-0.0)
    return plant.state_symbols.index(s), vals


def special_cases() -> list[Special]:
    """Singular states, zero current, a current below ``limits.i_min`` and no real
    current, for every function whose wrapper makes that check
    (:attr:`FunctionSpec.checks`)."""
    plant = api.plant()
    specs = {s.name: s for s in function_specs(plant)}
    dflt = api.header_defaults()
    gi, gvals = _gap_values(plant)
    out = []
    for f in api.functions():
        s = specs[f.name]
        for chk in s.checks:
            if chk.startswith("gap:"):
                arg = f.arg(chk.split(":")[1])
                out += [Special(f.name, arg, gi, v, "ERR_SINGULAR", f"singular gap, "
                                f"{f.args[arg]}[{gi}] = {v!r}") for v in gvals]
            elif chk == "low_gain":
                # the state (``xa_<name>``: a controller's (x, z), the plant's x first)
                arg = f.arg(next(k for k in f.args if k == "x" or k.startswith("xa_")))
                out += [Special(f.name, arg, plant.current_index, v, "ERR_LOW_GAIN",
                                f"current x[{plant.current_index}] = {v!r}") for v in (0.0, 1e-30)]
            elif chk == MIN_CURRENT:  # limits.i_min above the nominal |current|
                xk = next(k for k in f.args if k == "x" or k.startswith("xa_"))
                ic, elem = plant.current_index, limits_vector(plant).index("i_min")
                v = 2.0 * abs(dflt[xk][ic]) + 1.0
                out.append(Special(f.name, f.arg(LIMITS_KEY), elem, v, "ERR_LOW_GAIN",
                                   f"limits.i_min = {v!r} > |{xk}[{ic}]| (current)"))
            elif chk == "domain":
                arg, elem, v = _no_real_current(s, f, dflt)
                out.append(Special(f.name, arg, elem, v, "ERR_DOMAIN",
                                   f"no real current, {f.args[arg]}[{elem}] = {v!r}"))
    return out


def _no_real_current(spec, f, dflt):
    """The last flat coordinate that makes the flat inverse's radicand negative."""
    wm = dict(spec.aux)["Wm"]
    syms = [x for k in spec.arg_kinds() for x in k.symbols]
    vals = [v for k in f.args for v in dflt[k]]
    fn = sp.lambdify([syms], wm, "math")
    arg = f.arg("F")
    start = sum(f.lengths[:arg])
    elem = f.lengths[arg] - 1
    for e in range(0, 9):
        row = list(vals)
        row[start + elem] = -(10.0 ** e)
        if fn(row) < 0:
            return arg, elem, 10.0 * row[start + elem]
    raise RuntimeError("no negative radicand found")


@dataclass(frozen=True)
class Adversarial:
    """One call of an error path: ``fn`` on ``args`` (every argument, nominal except the
    bad one) must return ``status`` and write nothing."""

    fn: str
    what: str
    args: tuple[tuple[float, ...], ...]
    status: str


def adversarial_calls() -> list[Adversarial]:
    """Every error path of every function, from the header's nominal point: NaN and
    +-inf in each element of each argument (the voltage limit: NaN, 0, -1, -inf are
    ERR_PARAM, +inf is no limit), every :func:`invalid_vectors` row in each validated
    argument, and every :func:`special_cases` row (singular gap, zero current, no real
    current).  The expected statuses are the documented contract, valid in both
    precisions (every value is float-representable or rounds to the same verdict)."""
    dflt = api.header_defaults()
    inv = invalid_vectors()
    spc = special_cases()
    meta = api.vector_kinds()
    limit_elems = limit_elements()
    out = []
    for f in api.functions():
        base = [tuple(dflt[k]) for k in f.args]

        def call(what, status, arg, values, f=f, base=base):
            args = list(base)
            args[arg] = tuple(values)
            out.append(Adversarial(f.name, what, tuple(args), status))

        for a, k in enumerate(f.args):
            for e in range(len(base[a])):
                for v in (math.nan, math.inf, -math.inf):
                    row = list(base[a])
                    row[e] = v
                    if k in limit_elems:  # its validator checks NaN and inf
                        st = "OK" if v == math.inf and e in limit_elems[k] else "ERR_PARAM"
                    else:
                        st = "ERR_NONFINITE"
                    call(f"{k}[{e}] = {v}", st, a, row)
            if k == "umax":
                for v in (0.0, -0.0, -1.0, 1e-310):
                    call(f"umax = {v!r}", "ERR_PARAM", a, [v])
            if meta[k]["validated"]:
                for i in inv:
                    if i.kind == k:
                        call(i.what, "ERR_PARAM", a, i.values)
        for sp_ in spc:
            if sp_.fn == f.name:
                row = list(base[sp_.arg])
                row[sp_.elem] = sp_.value
                call(sp_.what, sp_.status, sp_.arg, row)
    return out


def model_mismatch() -> np.ndarray:
    """The controller's model: one admissible random plant near the defaults
    (``Vector.sample``, spread :data:`MODEL_SPREAD`, fixed seed)."""
    return api.plant().params.sample(np.random.default_rng(MODEL_SEED), 1, MODEL_SPREAD)[0]


def stage_roles() -> list[StageRoles]:
    """Every function with a ``umax`` and a ``plant_ctrl`` argument, with its controller
    (outputs ``["u"]``, the stage's other arguments with ``plant_ctrl`` as the plant)
    and its plant vector field (outputs = the stage's other outputs, an input ``u``)."""
    plant = api.plant()
    fns = api.functions()
    aux = {s.name: dict(s.aux) for s in function_specs(plant)}
    out = []
    for st in fns:
        if "umax" not in st.args or "plant_ctrl" not in st.args or st.args[0] != "x":
            continue  # (a stage on (x, z) of a controller with states has no such split)
        want = [k for k in st.args if k not in ("plant_ctrl", "umax")]
        ctrl = next(f for f in fns if f.outputs == ("u",) and list(f.args) == want)
        xdot = tuple(o for o in st.outputs if o != "u")
        rhs = next(f for f in fns if f.outputs == xdot and "u" in f.args)
        ctrl_from = tuple(st.arg("plant_ctrl") if k == "plant" else st.arg(k) for k in ctrl.args)
        rhs_from = tuple(-1 if k == "u" else st.arg(k) for k in rhs.args)
        out.append(StageRoles(st.name, ctrl.name, rhs.name, st.arg("plant"),
                              st.arg("plant_ctrl"), st.arg("umax"), ctrl_from, rhs_from,
                              st.outputs.index("u"), tuple(st.outputs.index(o) for o in xdot),
                              _low_gain_field(ctrl, aux[ctrl.name]["p"])))
    return out


def _low_gain_field(ctrl, p_expr) -> int:
    """A plant field that, set to 1e-30, makes the controller's input gain |p| < P_MIN."""
    plant = api.plant()
    spec = next(s for s in function_specs(plant) if s.name == ctrl.name)
    syms = [x for k in spec.arg_kinds() for x in k.symbols]
    dflt = api.header_defaults()
    vals = [v for k in ctrl.args for v in dflt[k]]
    fn = sp.lambdify([syms], p_expr, "math")
    start = sum(ctrl.lengths[:ctrl.arg("plant")])
    for i in range(ctrl.lengths[ctrl.arg("plant")]):
        row = list(vals)
        row[start + i] = 1e-30
        if abs(fn(row)) < plant.p_threshold.value:
            return i
    return -1


def limit_elements() -> dict[str, tuple[int, ...]]:
    """``{kind: elements that may be +inf}`` of every argument kind admitting +inf (the
    voltage limits ``umax`` and ``limits``): such a kind's validator, not the finiteness
    check, rejects its NaN and infinite elements (``ERR_PARAM``); +inf in a listed element
    is "no limit" (``OK``), and the last output u is then clipped to that element."""
    kinds = _kinds()
    return {k: tuple(i for i, f in enumerate(kinds[k].vector.fields) if f.infinite)
            for k in api.vector_kinds() if kinds[k].vector is not None
            and not kinds[k].vector.finite_required}


def _lit(v: float) -> str:
    if v == math.inf:  # a limit's "none" (NO_LIMIT)
        return "(double)INFINITY"
    if not math.isfinite(v):
        raise ValueError(f"non-finite test value {v}")
    return "-0.0" if v == 0 and math.copysign(1, v) < 0 else repr(float(v))


def _c_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', "'") + '"'


def _ints(v) -> str:
    return "{" + ", ".join(str(i) for i in v) + "}" if len(v) else "{-1}"


def write_cases_header(path: Path) -> Path:
    """``harness_cases.h``: the tables above as C (double literals, exact)."""
    mp = api.plant().macro_prefix
    inv, spc, stg = invalid_vectors(), special_cases(), stage_roles()
    maxlen = max(len(i.values) for i in inv)
    model = model_mismatch()
    L = ["/* Written by maglev_sym.embedded.cases from the declarations -- do not edit. */",
         "#ifndef MAGLEV_HARNESS_CASES_H", "#define MAGLEV_HARNESS_CASES_H", "",
         f"#define HC_MAXLEN {maxlen}",
         "typedef struct { const char *kind; const char *what; double v[HC_MAXLEN]; } "
         "hc_invalid_t;",
         "typedef struct { const char *fn; int arg; int elem; double value; int status; "
         "const char *what; } hc_special_t;",
         "typedef struct { const char *stage; const char *ctrl; const char *rhs; int plant_arg;"
         " int ctrl_plant_arg; int umax_arg; int ctrl_from[HARNESS_MAXARG]; "
         "int rhs_from[HARNESS_MAXARG]; int u_out; int xdot_out[HARNESS_MAXOUT]; "
         "int low_gain_elem; } hc_stage_t;", "",
         "/* every validated kind: values violating a declared constraint */",
         "static const hc_invalid_t hc_invalid[] = {"]
    L += [f"  {{{_c_str(i.kind)}, {_c_str(i.what)}, {{{', '.join(map(_lit, i.values))}}}}},"
          for i in inv]
    L += ["};", "#define HC_NINVALID ((int)(sizeof hc_invalid / sizeof hc_invalid[0]))", "",
          "/* wrapper checks (FunctionSpec.checks): singular gap, zero current, no real current */",
          "static const hc_special_t hc_special[] = {"]
    L += [f"  {{{_c_str(s.fn)}, {s.arg}, {s.elem}, {_lit(s.value)}, {mp}{s.status}, "
          f"{_c_str(s.what)}}}," for s in spc]
    L += ["};", "#define HC_NSPECIAL ((int)(sizeof hc_special / sizeof hc_special[0]))", "",
          "/* fused stages and their parts */", "static const hc_stage_t hc_stage[] = {"]
    L += [f"  {{{_c_str(r.stage)}, {_c_str(r.ctrl)}, {_c_str(r.rhs)}, {r.plant_arg}, "
          f"{r.ctrl_plant_arg}, {r.umax_arg}, {_ints(r.ctrl_from)}, {_ints(r.rhs_from)}, "
          f"{r.u_out}, {_ints(r.xdot_out)}, {r.low_gain_elem}}}," for r in stg]
    L += ["};", "#define HC_NSTAGE ((int)(sizeof hc_stage / sizeof hc_stage[0]))", "",
          "/* kinds admitting +inf (limits): their validator rejects NaN and inf (ERR_PARAM);",
          " * +inf in the listed element is no limit, and bounds |u| (the last output) */",
          "typedef struct { const char *kind; int elem; } hc_limit_t;",
          "static const hc_limit_t hc_limit[] = {"]
    L += [f"  {{{_c_str(k)}, {e}}}," for k, es in limit_elements().items() for e in es]
    L += ["};", "#define HC_NLIMIT ((int)(sizeof hc_limit / sizeof hc_limit[0]))",
          "/* the element of `kind` that may be +inf, or -1 (a kind not admitting +inf) */",
          "static int hc_limit_elem(const char *kind)", "{", "  int i;",
          "  for (i = 0; i < HC_NLIMIT; ++i) {",
          "    if (strcmp(hc_limit[i].kind, kind) == 0) {", "      return hc_limit[i].elem;",
          "    }", "  }", "  return -1;", "}", "",
          "/* the controller's model plant_ctrl of the stage checks (admissible, != plant) */",
          f"static const double hc_model[{len(model)}] = {{{', '.join(map(_lit, model))}}};",
          "", "#endif", ""]
    path = Path(path)
    path.write_text("\n".join(L))
    return path
