"""``init`` / ``step`` / ``reset`` of one controller, on the split kernel of its law.

The law's kernel is the controller's FunctionSpec (:mod:`..functions`) split into its
parameter-only part (``<h>pre_<name>``, evaluated by init) and the per-sample part
(``<h>law_<name>``, with the gap and input-gain guards inside), as the simulator's loops
use them (:mod:`..simulator.split`).  ``step`` makes the checks in a fixed order and
changes the context only when all of them pass (docs/FIRMWARE_STEP.md):

NULL -> not initialised -> non-finite input -> measurement out of range -> zero gap of
the measurement -> observer -> estimated state out of range -> the law's guards ->
non-finite result.  On success it writes u (the clipped voltage, for every controller),
the new estimate, the controller's states ``z += Ts z'`` (forward Euler at the sample
instants, as the simulator's zero-order-hold loop) and the state it used.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from ...controllers import controllers
from ...symbolic.observer import derive_observer
from ..c_printer import Guard, print_guarded_kernel, print_kernel
from ..functions import function_specs
from ..limits import guard_thresholds
from ..simulator.split import split_kernel
from ..sympy_to_casadi import to_casadi
from ..target import Target
from .names import READY, STEP_FIELDS, FwNames
from .observer_c import n_chain

__all__ = ["law_kernel", "controller_lines", "ctx_struct", "prototypes", "range_helpers"]


@cache
def law_kernel(plant, controller_name: str):
    """(the FunctionSpec of the law, its :class:`SplitKernel`)."""
    spec = next(s for s in function_specs(plant) if s.name == controller_name)
    return spec, split_kernel(spec)


def ctx_struct(n: FwNames, c) -> list[str]:
    """The typedef of a controller's context."""
    T, mp = n.T, n.mp
    _, sk = law_kernel(n.plant, c.name)
    L = [f"/* {c.title}: the controller's context (caller-allocated, no global state; set",
         f" * by {n.p}{c.name}_init, read-only to the firmware) */", "typedef struct {",
         f"  {T} q[{max(sk.nq, 1)}]; /* the law's parameter-only terms (init) */",
         f"  {T} plant[{mp}NPLANT]; /* the plant parameters, validated */",
         f"  {T} umax; /* the voltage limit [V] */", f"  {T} ts; /* the sample period [s] */",
         f"  {n.t('observer')} obs; /* the observer */",
         f"  {T} x[{mp}NX]; /* the state the last successful step used (measured, estimated) */"]
    if c.states:
        L.append(f"  {T} z[{len(c.states)}]; /* the controller's states (" +
                 ", ".join(z.name for z in c.states) + ") */")
    return L + [f"  int ready; /* {READY:#x} after a successful init */", f"}} {n.ctx(c)};", ""]


def prototypes(n: FwNames, c) -> list[str]:
    """The prototypes of a controller's init, step, reset, state and ctx_size."""
    T, p, x = n.T, n.p, n.ctx(c)
    return [f"int {p}{c.name}_init({x} *ctx, const {n.t('plant')} *plant,",
            f"    const {n.gains(c)} *gains, const {n.t('limits')} *limits, {T} ts);",
            f"int {p}{c.name}_step({x} *ctx, const {n.t('meas')} *y, const {n.t('ref')} *ref,",
            f"    {T} *u);",
            f"int {p}{c.name}_reset({x} *ctx);",
            f"int {p}{c.name}_state(const {x} *ctx, {T} *x);",
            f"size_t {p}{c.name}_ctx_size(void);", ""]


def range_helpers(n: FwNames) -> list[str]:
    """``<h>in_range`` (the whole state) and ``<h>meas_in_range`` (the measurements),
    from the plant's declared ``state_range``, and ``<h>gap_ok`` of the measurements."""
    pl, T, h = n.plant, n.T, n.h
    if len(pl.state_range) != pl.n:
        raise ValueError(f"{pl.name}: state_range needs {pl.n} (low, high) pairs")

    def conj(idx):
        return " &&\n          ".join(
            f"({v} >= {n.prec.lit(pl.state_range[i][0])}) && "
            f"({v} <= {n.prec.lit(pl.state_range[i][1])})" for v, i in idx)

    meas = [(f"y[{k}]", i) for k, i in enumerate(n.measured)]
    xs = pl.state_symbols
    y = ca.SX.sym("y", len(n.measured))
    gap = to_casadi(pl.gap, {xs[i]: y[k] for k, i in enumerate(n.measured)}, {})
    return ["/* the state within the plant's declared physical range */",
            f"static int {h}in_range(const {T} *x)", "{",
            f"  return ({conj((f'x[{i}]', i) for i in range(pl.n))}) ? 1 : 0;", "}", "",
            f"static int {h}meas_in_range(const {T} *y)", "{",
            f"  return ({conj(meas)}) ? 1 : 0;", "}", "",
            "/* the gap function of the measurements */",
            print_kernel(ca.Function("gap", [y], [gap]), f"{h}gap", ["y"], n.prec)]


def _init(n: FwNames, c, sk) -> list[str]:
    T, p, h, mp = n.T, n.p, n.h, n.mp
    no = n_chain(n)
    pf = n.plant.params.fields
    gf = c.gains.fields
    tiny = "DBL_MIN" if T == "double" else "FLT_MIN"
    L = [f"int {p}{c.name}_init({n.ctx(c)} *ctx, const {n.t('plant')} *plant,",
         f"    const {n.gains(c)} *gains, const {n.t('limits')} *limits, {T} ts)", "{",
         f"  {T} pv[{mp}NPLANT];", f"  {T} gv[{len(gf)}];", f"  {T} tw[2];",
         f"  {T} mats[{3 * no * no + no}];", "  int status;", "  int i;",
         "  if ((ctx == NULL) || (plant == NULL) || (gains == NULL) || (limits == NULL)) {",
         f"    status = {mp}ERR_NULL;", "  } else {", "    ctx->ready = 0;"]
    L += [f"    pv[{i}] = plant->{f.name};" for i, f in enumerate(pf)]
    L += [f"    gv[{i}] = gains->{f.name};" for i, f in enumerate(gf)]
    L += ["    tw[0] = ts;", "    tw[1] = limits->observer_bandwidth;",
          f"    if (({h}all_finite(pv, {mp}NPLANT) == 0) || ({h}all_finite(gv, {len(gf)}) == 0) ||",
          f"        ({h}all_finite(tw, 2) == 0) || (isnan(limits->u_max) != 0)) {{",
          f"      status = {mp}ERR_NONFINITE;",
          f"    }} else if (({h}valid_plant(pv) == 0) ||"
          + (f" ({h}valid_{c.gains.name}(gv) == 0) ||" if c.gains.validated else ""),
          f"               !(limits->u_max >= {tiny}) || !(ts >= {tiny}) || !(tw[1] >= {tiny})) {{",
          f"      status = {mp}ERR_PARAM;", "    } else {",
          f"      {h}pre_{c.name}(pv, gv, ctx->q);",
          f"      tw[1] = {n.prec.fn('exp')}(-(limits->observer_bandwidth * ts));",
          f"      {h}obs_pre(pv, tw, mats);",
          f"      if (({h}all_finite(ctx->q, {max(sk.nq, 1)}) == 0) ||"
          f" ({h}all_finite(mats, {3 * no * no + no}) == 0)) {{",
          f"        status = {mp}ERR_OVERFLOW;", "      } else {",
          f"        for (i = 0; i < {no * no}; ++i) {{",
          "          ctx->obs.ad[i] = mats[i];", f"          ctx->obs.b0[i] = mats[{no * no} + i];",
          f"          ctx->obs.b1[i] = mats[{2 * no * no} + i];", "        }",
          f"        for (i = 0; i < {no}; ++i) {{", f"          ctx->obs.l[i] = mats[{3 * no * no} + i];",
          "        }", f"        for (i = 0; i < {mp}NPLANT; ++i) {{", "          ctx->plant[i] = pv[i];",
          "        }", "        ctx->umax = limits->u_max;", "        ctx->ts = ts;",
          f"        ctx->ready = {READY:#x};", f"        status = {p}{c.name}_reset(ctx);", "      }",
          "    }", "  }", "  return status;", "}", ""]
    if sk.nq == 0:  # the pre kernel writes nothing; q[0] is a placeholder
        L = [ln.replace(f"      {h}pre_{c.name}(pv, gv, ctx->q);",
                        f"      ctx->q[0] = {n.prec.lit(0.0)};") for ln in L]
    return L


def _reset_state(n: FwNames, c) -> list[str]:
    T, p, mp, no = n.T, n.p, n.mp, n_chain(n)
    nz = len(c.states)
    L = [f"int {p}{c.name}_reset({n.ctx(c)} *ctx)", "{", "  int status;", "  int i;",
         "  if (ctx == NULL) {", f"    status = {mp}ERR_NULL;",
         f"  }} else if (ctx->ready != {READY:#x}) {{", f"    status = {mp}ERR_PARAM;", "  } else {",
         f"    for (i = 0; i < {no}; ++i) {{", f"      ctx->obs.xhat[i] = {n.prec.lit(0.0)};",
         f"      ctx->obs.phi_prev[i] = {n.prec.lit(0.0)};", "    }",
         f"    for (i = 0; i < {mp}NX; ++i) {{", f"      ctx->x[i] = {n.prec.lit(0.0)};", "    }"]
    if nz:
        L += [f"    for (i = 0; i < {nz}; ++i) {{", f"      ctx->z[i] = {n.prec.lit(0.0)};", "    }"]
    L += ["    ctx->obs.started = 0;", f"    status = {mp}OK;", "  }", "  return status;", "}", ""]
    L += [f"int {p}{c.name}_state(const {n.ctx(c)} *ctx, {T} *x)", "{", "  int status;",
          "  int i;", "  if ((ctx == NULL) || (x == NULL)) {", f"    status = {mp}ERR_NULL;",
          f"  }} else if (ctx->ready != {READY:#x}) {{", f"    status = {mp}ERR_PARAM;", "  } else {",
          f"    for (i = 0; i < {mp}NX; ++i) {{", "      x[i] = ctx->x[i];", "    }"]
    if nz:
        L += [f"    for (i = 0; i < {nz}; ++i) {{", f"      x[{mp}NX + i] = ctx->z[i];", "    }"]
    L += [f"    status = {mp}OK;", "  }", "  return status;", "}", "",
          f"size_t {p}{c.name}_ctx_size(void)", "{", f"  return sizeof({n.ctx(c)});", "}", ""]
    return L


def _assemble(n: FwNames, c) -> list[str]:
    """C lines filling ``xa`` from the measurements, the estimate and z."""
    obs = derive_observer(n.plant)
    L = []
    for i in range(n.plant.n):
        if i in obs.measured:
            L.append(f"        xa[{i}] = ym[{obs.measured.index(i)}];")
        else:
            L.append(f"        xa[{i}] = xhat[{obs.chain.index(i)}];")
    L += [f"        xa[{n.plant.n + k}] = ctx->z[{k}];" for k in range(len(c.states))]
    return L


def _step(n: FwNames, c, spec, sk) -> list[str]:
    T, p, h, mp = n.T, n.p, n.h, n.mp
    obs = derive_observer(n.plant)
    no, nm, nz, nr = n_chain(n), len(obs.measured), len(c.states), n.n_ref
    nx = n.plant.n + nz
    nbuf = spec.n_out + len(spec.aux)
    meas = [n.plant.state[i].name for i in obs.measured]
    ycm = obs.measured.index(obs.chain[obs.measured_chain])
    law_args = "xa, r, &ctx->umax, ctx->q, out" if "umax" in sk.kept else "xa, r, ctx->q, out"
    L = [f"int {p}{c.name}_step({n.ctx(c)} *ctx, const {n.t('meas')} *y, const {n.t('ref')} *ref,",
         f"    {T} *u)", "{", f"  {T} ym[{nm}];", f"  {T} r[{nr}];", f"  {T} g;", f"  {T} phi[{no}];",
         f"  {T} xhat[{no}];", f"  {T} xa[{nx}];", f"  {T} out[{nbuf}];", "  int status;", "  int i;",
         "  if ((ctx == NULL) || (y == NULL) || (ref == NULL) || (u == NULL)) {",
         f"    status = {mp}ERR_NULL;", f"  }} else if (ctx->ready != {READY:#x}) {{",
         f"    status = {mp}ERR_PARAM;", "  } else {"]
    L += [f"    ym[{k}] = y->{m};" for k, m in enumerate(meas)]
    L += [f"    r[{k}] = ref->{STEP_FIELDS[k]};" for k in range(nr)]
    gap_min = guard_thresholds(spec, Target(n.plant, n.prec))["gap"]
    L += [f"    if (({h}all_finite(ym, {nm}) == 0) || ({h}all_finite(r, {nr}) == 0)) {{",
          f"      status = {mp}ERR_NONFINITE;", f"    }} else if ({h}meas_in_range(ym) == 0) {{",
          f"      status = {mp}ERR_RANGE;", "    } else {",
          "      /* finite and in range: the gap of the measurements before phi divides by it */",
          f"      {h}gap(ym, &g);", f"      status = ({n.prec.fn('fabs')}(g) >= {gap_min}) ? "
          f"{mp}OK : {mp}ERR_SINGULAR;", "    }",
          f"    if (status == {mp}OK) {{",
          f"      {h}phi(ym, ctx->plant, phi);",
          f"      {h}obs_update(&ctx->obs, phi, ym[{ycm}], xhat);",
          f"      if (({h}all_finite(phi, {no}) == 0) || ({h}all_finite(xhat, {no}) == 0)) {{",
          f"        status = {mp}ERR_OVERFLOW;", "      } else {"]
    L += _assemble(n, c)
    L += [f"        if ({h}in_range(xa) == 0) {{", f"          status = {mp}ERR_RANGE;",
          "        } else {", f"          status = {h}law_{c.name}({law_args});",
          f"          if ((status == {mp}OK) && ({h}all_finite(out, {nbuf}) == 0)) {{",
          f"            status = {mp}ERR_OVERFLOW;", "          }", "        }",
          "      }", "    }"]
    L += _commit(n, c, spec, nz, no)
    return L + ["  }", "  return status;", "}", ""]


def _commit(n: FwNames, c, spec, nz: int, no: int) -> list[str]:
    """The end of step: the new z checked, then everything written at once."""
    T, h, mp = n.T, n.h, n.mp
    L = [f"    if (status == {mp}OK) {{", f"      {T} un = out[{spec.n_out - 1}];"]
    if nz:
        L += [f"      {T} zn[{nz}];", f"      for (i = 0; i < {nz}; ++i) {{",
              "        zn[i] = ctx->z[i] + (ctx->ts * out[i]);", "      }",
              f"      if ({h}all_finite(zn, {nz}) == 0) {{", f"        status = {mp}ERR_OVERFLOW;",
              "      } else {", f"        for (i = 0; i < {nz}; ++i) {{", "          ctx->z[i] = zn[i];",
              "        }", "      }"]
    else:  # a static law: the kernel's u is not clipped (the clip is its caller's)
        L += ["      if (un > ctx->umax) {", "        un = ctx->umax;",
              "      } else if (un < -ctx->umax) {", "        un = -ctx->umax;", "      } else {",
              "        /* within the limit */", "      }"]
    L += [f"      if (status == {mp}OK) {{", f"        for (i = 0; i < {no}; ++i) {{",
          "          ctx->obs.xhat[i] = xhat[i];", "          ctx->obs.phi_prev[i] = phi[i];",
          "        }", "        ctx->obs.started = 1;", f"        for (i = 0; i < {mp}NX; ++i) {{",
          "          ctx->x[i] = xa[i];", "        }", "        *u = un;", "      }", "    }"]
    return L


def controller_lines(n: FwNames, c) -> list[str]:
    """The kernels and the init / reset / state / step of controller ``c``."""
    spec, sk = law_kernel(n.plant, c.name)
    tg = Target(n.plant, n.prec)
    th = guard_thresholds(spec, tg)
    fabs = n.prec.fn("fabs")
    guards = [Guard(spec.n_out + i, f"!({fabs}({{w}}) >= {th['gap' if nm == 'gap' else 'low_gain']})",
                    tg.st("ERR_SINGULAR" if nm == "gap" else "ERR_LOW_GAIN"))
              for i, (nm, _) in enumerate(spec.aux) if nm in ("gap", "p")]
    run_names = (["xa" if a != "ref" else "r" for a in sk.varying] + list(sk.kept) + ["q"])
    L = [f"/* {c.name}: {c.title} */"]
    if sk.nq:
        L.append(print_kernel(sk.pre, f"{n.h}pre_{c.name}", ["plant", "gains"], n.prec))
    L.append(print_guarded_kernel(sk.run, f"{n.h}law_{c.name}", run_names, guards,
                                  tg.st("OK"), n.prec))
    return L + _reset_state(n, c) + _init(n, c, sk) + _step(n, c, spec, sk)


def all_controllers():
    """The registered controllers, in registry order."""
    return list(controllers().values())
