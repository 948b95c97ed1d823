"""The static helpers every controller's init / step / reset shares, and the source's macros.

``<h>copy`` and ``<h>zero`` (the loops over a vector), ``<h>euler`` (z + Ts z', checked),
``<h>plant_vector`` (the named plant struct into the kernels' parameter vector), the
plant's declared physical range (``<h>in_range`` of the state, ``<h>meas_in_range`` of
the measurements, their bounds named by macros), ``<h>gap`` of the measurements, and
``<h>sample``: one sample's checks and observer, the part of every step before its law.
With them each entry point's control flow is a flat sequence of checks (clang-tidy's
cognitive complexity; docs/FIRMWARE_STEP.md) and every local is declared in the block
that uses it (cppcheck's variableScope).
"""

from __future__ import annotations

import casadi as ca

from ...symbolic.observer import derive_observer
from ..c_printer import print_kernel
from ..sympy_to_casadi import to_casadi
from .names import READY, STEP_FIELDS, FwNames
from .oscillator import ANCHOR_BITS

__all__ = ["source_macros", "vector_helpers", "range_helpers", "sample_lines", "gap_min"]


def gap_min(n: FwNames) -> str:
    """The macro of the smallest gap the step accepts (the plant's gap threshold)."""
    return f"{n.tp}{n.plant.gap_threshold.name}"


def _bound(n: FwNames, i: int, side: str) -> str:
    return f"{n.H}{n.plant.state[i].name.upper()}_{side}"


def source_macros(n: FwNames, controllers, nout) -> list[str]:
    """The source's own macros: the ready value, the buffer sizes, the declared range.

    ``nout(c)``: the length of controller ``c``'s law kernel buffer.
    """
    H, no = n.H, n.nchain
    L = ["/* ---- the firmware's constants (printed by the generator) ---- */",
         f"#define {n.ready} {READY:#x} /* ctx->ready after a successful init */",
         f"#define {H}NMATS ((3 * ({no} * {no})) + {no}) /* obs_pre's output: Ad, B0, B1, L */",
         f"#define {H}ANCHOR_MASK {(1 << ANCHOR_BITS) - 1}U /* the oscillator is re-anchored "
         f"every 2^{ANCHOR_BITS} samples */"]
    L += [f"#define {n.nout(c)} {nout(c)} /* {c.name}: the law's outputs and the values its "
          "guards test */" for c in controllers]
    L.append("/* the plant's declared physical range (Plant.state_range) */")
    for i, (lo, hi) in enumerate(n.plant.state_range):
        unit = n.plant.state[i].unit
        L += [f"#define {_bound(n, i, 'LOW')} {n.prec.lit(lo)} /* [{unit}] */",
              f"#define {_bound(n, i, 'HIGH')} {n.prec.lit(hi)} /* [{unit}] */"]
    return L + [""]


def vector_helpers(n: FwNames, with_euler: bool) -> list[str]:
    """``<h>copy``, ``<h>zero``, ``<h>plant_vector`` and (if a controller has states,
    ``with_euler``) ``<h>euler``."""
    T, h = n.T, n.h
    L = ["/* dst = src (len elements) */",
         f"static void {h}copy({T} *dst, const {T} *src, int len)", "{", "  int i;",
         "  for (i = 0; i < len; ++i) {", "    dst[i] = src[i];", "  }", "}", "",
         "/* dst = 0 (len elements) */", f"static void {h}zero({T} *dst, int len)", "{",
         "  int i;", "  for (i = 0; i < len; ++i) {", f"    dst[i] = {n.prec.lit(0.0)};", "  }",
         "}", ""]
    if with_euler:
        L += ["/* znext += period zdot (forward Euler, len elements): 1 if every result is "
              "finite */",
              f"static int {h}euler({T} *znext, {T} period, const {T} *zdot, int len)", "{",
              "  int i;", "  for (i = 0; i < len; ++i) {",
              "    znext[i] = znext[i] + (period * zdot[i]);", "  }",
              f"  return {h}all_finite(znext, len);", "}", ""]
    L += ["/* the named plant struct as the kernels' parameter vector (declared order) */",
          f"static void {h}plant_vector(const {n.t('plant')} *plant, {T} *pvec)", "{"]
    L += [f"  pvec[{i}] = plant->{f.name};" for i, f in enumerate(n.plant.params.fields)]
    return L + ["}", ""]


def range_helpers(n: FwNames) -> list[str]:
    """``<h>in_range`` (the whole state) and ``<h>meas_in_range`` (the measurements),
    from the plant's declared ``state_range``, and ``<h>gap`` of the measurements."""
    pl, T, h = n.plant, n.T, n.h
    if len(pl.state_range) != pl.n:
        raise ValueError(f"{pl.name}: state_range needs {pl.n} (low, high) pairs")

    def conj(idx):
        return " &&\n          ".join(
            f"({v} >= {_bound(n, i, 'LOW')}) && ({v} <= {_bound(n, i, 'HIGH')})"
            for v, i in idx)

    meas = [(f"meas[{k}]", i) for k, i in enumerate(n.measured)]
    xs = pl.state_symbols
    y = ca.SX.sym("y", len(n.measured))
    gap = to_casadi(pl.gap, {xs[i]: y[k] for k, i in enumerate(n.measured)}, {})
    return ["/* the state within the plant's declared physical range */",
            f"static int {h}in_range(const {T} *state)", "{",
            f"  return ({conj((f'state[{i}]', i) for i in range(pl.n))}) ? 1 : 0;", "}", "",
            "/* the measurements within the plant's declared physical range */",
            f"static int {h}meas_in_range(const {T} *meas)", "{",
            f"  return ({conj(meas)}) ? 1 : 0;", "}", "",
            "/* the gap function of the measurements */",
            print_kernel(ca.Function("gap", [y], [gap]), f"{h}gap", ["meas"], n.prec)]


def sample_lines(n: FwNames) -> list[str]:
    """The sample struct and ``<h>sample``: checks 3 to 6 of the step and the observer."""
    T, h, mp, no, pl = n.T, n.h, n.mp, n.nchain, n.plant
    obs = derive_observer(pl)
    nm = len(obs.measured)
    ycm = obs.measured.index(obs.chain[obs.measured_chain])
    st = n.t("sample")
    L = ["/* one sample: the measurements and the reference (from the structs), phi and the",
         " * observer's new estimate -- the part of every step before the law */",
         "typedef struct {",
         f"  {T} meas[{nm}]; /* the measurements (" +
         ", ".join(pl.state[i].name for i in obs.measured) + ") */",
         f"  {T} yref[{mp}NREF]; /* y* and its derivatives */",
         f"  {T} phi[{no}]; /* phi at this sample */",
         f"  {T} xhat[{no}]; /* the new estimate of the chain */", f"}} {st};", "",
         "/* the step's checks of the measurements and the reference (finite, in range, a",
         " * nonzero gap), then the observer and its finiteness: the status; smp is complete",
         " * on success */",
         f"static int {h}sample(const {n.t('meas')} *meas, const {n.t('ref')} *ref,",
         f"    const {n.t('observer')} *obs, int started, const {T} *plant, {st} *smp)", "{",
         "  int status;"]
    L += [f"  smp->meas[{k}] = meas->{pl.state[i].name};" for k, i in enumerate(obs.measured)]
    L += [f"  smp->yref[{k}] = ref->{STEP_FIELDS[k]};" for k in range(n.n_ref)]
    L += [f"  if (({h}all_finite(smp->meas, {nm}) == 0) || "
          f"({h}all_finite(smp->yref, {mp}NREF) == 0)) {{",
          f"    status = {mp}ERR_NONFINITE;", f"  }} else if ({h}meas_in_range(smp->meas) == 0) {{",
          f"    status = {mp}ERR_RANGE;", "  } else {", f"    {T} gap;",
          "    /* finite and in range: the gap of the measurements before phi divides by it */",
          f"    {h}gap(smp->meas, &gap);", f"    if ({n.prec.fn('fabs')}(gap) >= {gap_min(n)}) {{",
          f"      status = {mp}OK;", "    } else {", f"      status = {mp}ERR_SINGULAR;", "    }",
          "  }", f"  if (status == {mp}OK) {{", f"    {h}phi(smp->meas, plant, smp->phi);",
          f"    {h}obs_update(obs, started, smp->phi, smp->meas[{ycm}], smp->xhat);",
          f"    if (({h}all_finite(smp->phi, {no}) == 0) || ({h}all_finite(smp->xhat, {no}) == 0)) {{",
          f"      status = {mp}ERR_OVERFLOW;", "    }", "  }", "  return status;", "}", ""]
    return L
