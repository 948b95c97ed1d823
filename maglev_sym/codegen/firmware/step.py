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
instants, as the simulator's zero-order-hold loop) and the state it used.  The checks up to
the observer are the shared ``<h>sample`` (:mod:`.helpers_c`), the loops the shared
``<h>copy`` / ``<h>zero`` / ``<h>euler``: each entry point is a flat sequence of checks.
"""

from __future__ import annotations

from functools import cache

from ...controllers import controllers
from ...symbolic.observer import derive_observer
from ..c_printer import Guard, print_guarded_kernel, print_kernel
from ..functions import function_specs
from ..limits import guard_thresholds
from ..simulator.split import split_kernel
from ..target import Target
from .names import READY, FwNames

__all__ = ["law_kernel", "controller_lines", "ctx_struct", "prototypes", "nout"]


@cache
def law_kernel(plant, controller_name: str):
    """(the FunctionSpec of the law, its :class:`SplitKernel`)."""
    spec = next(s for s in function_specs(plant) if s.name == controller_name)
    return spec, split_kernel(spec)


def ctx_struct(n: FwNames, c) -> list[str]:
    """The typedef of a controller's context (the scalars first, the two flags last: no
    padding)."""
    T, mp = n.T, n.mp
    _, sk = law_kernel(n.plant, c.name)
    L = [f"#define {n.nq(c)} {max(sk.nq, 1)} /* {c.name}: the law's parameter-only terms */",
         f"/* {c.title}: the controller's context (caller-allocated, no global state; set",
         f" * by {n.p}{c.name}_init, read-only to the firmware) */", "typedef struct {",
         f"  {T} q[{n.nq(c)}]; /* the law's parameter-only terms (init) */",
         f"  {T} plant[{mp}NPLANT]; /* the plant parameters, validated */",
         f"  {T} umax; /* the voltage limit [V] */", f"  {T} ts; /* the sample period [s] */",
         f"  {n.t('observer')} obs; /* the observer */",
         f"  {T} x[{mp}NX]; /* the state the last successful step used (measured, estimated) */"]
    if c.states:
        L.append(f"  {T} z[{len(c.states)}]; /* the controller's states (" +
                 ", ".join(z.name for z in c.states) + ") */")
    return L + ["  int started; /* 0 until the first sample has set the observer's estimate */",
                f"  int ready; /* {READY:#x} after a successful init */", f"}} {n.ctx(c)};", ""]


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


def _init(n: FwNames, c, sk) -> list[str]:
    T, p, h, mp = n.T, n.p, n.h, n.mp
    gf = c.gains.fields
    ng = Target(n.plant, n.prec).kinds[c.name].size_macro
    tiny = "DBL_MIN" if T == "double" else "FLT_MIN"
    pre = (f"      {h}pre_{c.name}(pvec, gvec, ctx->q);" if sk.nq
           else f"      ctx->q[0] = {n.prec.lit(0.0)}; /* the law has no parameter-only term */")
    L = [f"int {p}{c.name}_init({n.ctx(c)} *ctx, const {n.t('plant')} *plant,",
         f"    const {n.gains(c)} *gains, const {n.t('limits')} *limits, {T} ts)", "{",
         "  int status;",
         "  if ((ctx == NULL) || (plant == NULL) || (gains == NULL) || (limits == NULL)) {",
         f"    status = {mp}ERR_NULL;", "  } else {", f"    {T} pvec[{mp}NPLANT];",
         f"    {T} gvec[{ng}];", f"    {T} tlam[2];", "    ctx->ready = 0;",
         f"    {h}plant_vector(plant, pvec);"]
    L += [f"    gvec[{i}] = gains->{f.name};" for i, f in enumerate(gf)]
    L += ["    tlam[0] = ts;", "    tlam[1] = limits->observer_bandwidth;",
          f"    if (({h}all_finite(pvec, {mp}NPLANT) == 0) || ({h}all_finite(gvec, {ng}) == 0) ||",
          f"        ({h}all_finite(tlam, 2) == 0) || (isnan(limits->u_max) != 0)) {{",
          f"      status = {mp}ERR_NONFINITE;",
          f"    }} else if (({h}valid_plant(pvec) == 0) ||"
          + (f" ({h}valid_{c.gains.name}(gvec) == 0) ||" if c.gains.validated else ""),
          f"               !(limits->u_max >= {tiny}) || !(ts >= {tiny}) || !(tlam[1] >= {tiny})) {{",
          f"      status = {mp}ERR_PARAM;", "    } else {", f"      {T} mats[{n.H}NMATS];", pre,
          f"      tlam[1] = {n.prec.fn('exp')}(-(limits->observer_bandwidth * ts));",
          f"      {h}obs_pre(pvec, tlam, mats);",
          f"      if (({h}all_finite(ctx->q, {n.nq(c)}) == 0) ||"
          f" ({h}all_finite(mats, {n.H}NMATS) == 0)) {{",
          f"        status = {mp}ERR_OVERFLOW;", "      } else {",
          f"        {h}obs_set(&ctx->obs, mats);", f"        {h}copy(ctx->plant, pvec, {mp}NPLANT);",
          "        ctx->umax = limits->u_max;", "        ctx->ts = ts;",
          f"        ctx->ready = {n.ready};", f"        status = {p}{c.name}_reset(ctx);", "      }",
          "    }", "  }", "  return status;", "}", ""]
    return L


def _reset_state(n: FwNames, c) -> list[str]:
    T, p, h, mp = n.T, n.p, n.h, n.mp
    nz = len(c.states)
    head = ["  int status;", "  if (ctx == NULL) {", f"    status = {mp}ERR_NULL;",
            f"  }} else if (ctx->ready != {n.ready}) {{", f"    status = {mp}ERR_PARAM;",
            "  } else {"]
    L = [f"int {p}{c.name}_reset({n.ctx(c)} *ctx)", "{", *head,
         f"    {h}zero(ctx->obs.xhat, {n.nchain});", f"    {h}zero(ctx->obs.phi_prev, {n.nchain});",
         f"    {h}zero(ctx->x, {mp}NX);"]
    if nz:
        L.append(f"    {h}zero(ctx->z, {nz});")
    L += ["    ctx->started = 0;", f"    status = {mp}OK;", "  }", "  return status;", "}", ""]
    L += [f"int {p}{c.name}_state(const {n.ctx(c)} *ctx, {T} *x)", "{",
          *[ln.replace("(ctx == NULL)", "((ctx == NULL) || (x == NULL))") for ln in head],
          f"    {h}copy(x, ctx->x, {mp}NX);"]
    if nz:
        L.append(f"    {h}copy(&x[{mp}NX], ctx->z, {nz});")
    L += [f"    status = {mp}OK;", "  }", "  return status;", "}", "",
          f"size_t {p}{c.name}_ctx_size(void)", "{", f"  return sizeof({n.ctx(c)});", "}", ""]
    return L


def _assemble(n: FwNames, c) -> list[str]:
    """C lines filling ``state`` from the measurements, the estimate and z."""
    obs = derive_observer(n.plant)
    L = []
    for i in range(n.plant.n):
        if i in obs.measured:
            L.append(f"      state[{i}] = smp.meas[{obs.measured.index(i)}];")
        else:
            L.append(f"      state[{i}] = smp.xhat[{obs.chain.index(i)}];")
    L += [f"      state[{n.plant.n + k}] = ctx->z[{k}];" for k in range(len(c.states))]
    return L


def _step(n: FwNames, c, spec, sk) -> list[str]:
    T, p, h, mp = n.T, n.p, n.h, n.mp
    nz = len(c.states)
    nxa = Target(n.plant, n.prec).kinds[sk.varying[0]].size_macro
    umax = "&ctx->umax, " if "umax" in sk.kept else ""
    L = [f"int {p}{c.name}_step({n.ctx(c)} *ctx, const {n.t('meas')} *y, const {n.t('ref')} *ref,",
         f"    {T} *u)", "{", "  int status;",
         "  if ((ctx == NULL) || (y == NULL) || (ref == NULL) || (u == NULL)) {",
         f"    status = {mp}ERR_NULL;", f"  }} else if (ctx->ready != {n.ready}) {{",
         f"    status = {mp}ERR_PARAM;", "  } else {", f"    {n.t('sample')} smp;",
         f"    {T} state[{nxa}];", f"    {T} out[{n.nout(c)}];"]
    if nz:
        L.append(f"    {T} znext[{nz}];")
    L += [f"    status = {h}sample(y, ref, &ctx->obs, ctx->started, ctx->plant, &smp);",
          f"    if (status == {mp}OK) {{", *_assemble(n, c),
          f"      if ({h}in_range(state) == 0) {{", f"        status = {mp}ERR_RANGE;",
          "      } else {", f"        status = {h}law_{c.name}(state, smp.yref, {umax}ctx->q, out);",
          "      }", "    }",
          f"    if ((status == {mp}OK) && ({h}all_finite(out, {n.nout(c)}) == 0)) {{",
          f"      status = {mp}ERR_OVERFLOW;", "    }"]
    if nz:  # the controller's states: z + Ts z', checked before anything is written
        L += [f"    if (status == {mp}OK) {{", f"      {h}copy(znext, ctx->z, {nz});",
              f"      if ({h}euler(znext, ctx->ts, out, {nz}) == 0) {{",
              f"        status = {mp}ERR_OVERFLOW;", "      }", "    }"]
    L += [f"    if (status == {mp}OK) {{"]
    if nz:
        L += [f"      {h}copy(ctx->z, znext, {nz});", f"      *u = out[{spec.n_out - 1}];"]
    else:  # a static law: the kernel's u is not clipped (the clip is its caller's)
        L += [f"      {T} volt = out[0];", "      if (volt > ctx->umax) {",
              "        volt = ctx->umax;", "      } else if (volt < -ctx->umax) {",
              "        volt = -ctx->umax;", "      } else {", "        /* within the limit */",
              "      }", "      *u = volt;"]
    L += [f"      {h}copy(ctx->obs.xhat, smp.xhat, {n.nchain});",
          f"      {h}copy(ctx->obs.phi_prev, smp.phi, {n.nchain});", "      ctx->started = 1;",
          f"      {h}copy(ctx->x, state, {mp}NX);", "    }", "  }", "  return status;", "}", ""]
    return L


def nout(plant, c) -> int:
    """The length of controller ``c``'s law kernel buffer (its outputs and aux values)."""
    spec, _ = law_kernel(plant, c.name)
    return spec.n_out + len(spec.aux)


def controller_lines(n: FwNames, c) -> list[str]:
    """The kernels and the init / reset / state / step of controller ``c``."""
    spec, sk = law_kernel(n.plant, c.name)
    tg = Target(n.plant, n.prec)
    th = guard_thresholds(spec, tg)
    fabs = n.prec.fn("fabs")
    guards = [Guard(spec.n_out + i, f"!({fabs}({{w}}) >= {th['gap' if nm == 'gap' else 'low_gain']})",
                    tg.st("ERR_SINGULAR" if nm == "gap" else "ERR_LOW_GAIN"))
              for i, (nm, _) in enumerate(spec.aux) if nm in ("gap", "p")]
    run_names = (["xa" if a != "ref" else "yref" for a in sk.varying] + list(sk.kept) + ["pre"])
    L = [f"/* {c.name}: {c.title} */"]
    if sk.nq:
        L.append(print_kernel(sk.pre, f"{n.h}pre_{c.name}", ["plant", "gains"], n.prec))
    L.append(print_guarded_kernel(sk.run, f"{n.h}law_{c.name}", run_names, guards,
                                  tg.st("OK"), n.prec))
    return L + _reset_state(n, c) + _init(n, c, sk) + _step(n, c, spec, sk)


def all_controllers():
    """The registered controllers, in registry order."""
    return list(controllers().values())
