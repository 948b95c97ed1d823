"""The cheap sine reference of a fixed-rate loop: an incremental oscillator, re-anchored.

``(s, c) = (sin w t_k, cos w t_k)`` advances by one rotation per sample (four products),
renormalised to the unit circle by one Newton step (``g = (3 - s^2 - c^2) / 2``), and
every ``2^ANCHOR_BITS`` samples it is re-anchored on the exact tick-based phase
(``<prefix>ref_sine_ticks``, :mod:`..ticks`: the time reduced modulo the period in a
double-float, so the anchor's phase error does not grow with the time).  The error is
that of at most ``2^ANCHOR_BITS`` rotations by the rounded (sin w Ts, cos w Ts), measured
over a day of samples by :mod:`maglev_sym.embedded.oscillator` (docs/FIRMWARE_STEP.md).
The tick counter is 32 bits: at 1 kHz it wraps after 49.7 days, where the reference
restarts at t = 0 (the tick-based reference has the same range).
"""

from __future__ import annotations

from .names import READY, STEP_FIELDS, FwNames

__all__ = ["ANCHOR_BITS", "oscillator_struct", "oscillator_prototypes", "oscillator_lines"]

#: re-anchored every 2^ANCHOR_BITS samples (1.024 s at 1 kHz)
ANCHOR_BITS = 10


def oscillator_struct(n: FwNames) -> list[str]:
    T = n.T
    return ["/* the incremental sine oscillator (caller-allocated; set by "
            f"{n.p}fw_sine_osc_init) */", "typedef struct {",
            f"  {T} s; /* sin(w t_k) */", f"  {T} c; /* cos(w t_k) */",
            f"  {T} rs; /* sin(w Ts) */", f"  {T} rc; /* cos(w Ts) */",
            f"  {T} off; /* the offset c */",
            f"  {T} deriv[{n.n_ref}]; /* a, a w, a w^2, ...: the amplitudes of the derivatives */",
            f"  {T} unit[3]; /* (0, 1, w): the unit sine, for the anchor */",
            f"  {T} ts; /* the sample period [s] */",
            "  uint32_t tick; /* the sample count k (t_k = k Ts) */",
            f"  int ready; /* {READY:#x} after a successful init */",
            f"}} {n.t('sine_osc')};", ""]


def oscillator_prototypes(n: FwNames) -> list[str]:
    T, o = n.T, n.t("sine_osc")
    return [f"int {n.p}fw_sine_osc_init({o} *osc, const {n.t('sine')} *sine, {T} ts);",
            f"int {n.p}fw_sine_osc_next({o} *osc, {n.t('ref')} *ref);", ""]


def _phase(k: int) -> tuple[str, str]:
    """The k-th derivative of c + a sin: (the sign, sin or cos) of a w^k."""
    return [("", "s"), ("", "c"), ("-", "s"), ("-", "c")][k % 4]


def oscillator_lines(n: FwNames) -> list[str]:
    """The C of the oscillator's init and next."""
    T, p, mp, h, o = n.T, n.p, n.mp, n.h, n.t("sine_osc")
    tiny = "DBL_MIN" if T == "double" else "FLT_MIN"
    sin, cos = n.prec.fn("sin"), n.prec.fn("cos")
    L = [f"int {p}fw_sine_osc_init({o} *osc, const {n.t('sine')} *sine, {T} ts)", "{",
         f"  {T} v[3];", "  int status;", "  int k;",
         "  if ((osc == NULL) || (sine == NULL)) {", f"    status = {mp}ERR_NULL;", "  } else {",
         "    osc->ready = 0;", "    v[0] = sine->c;", "    v[1] = sine->a;", "    v[2] = sine->w;",
         f"    if (({h}all_finite(v, 3) == 0) || ({h}all_finite(&ts, 1) == 0)) {{",
         f"      status = {mp}ERR_NONFINITE;",
         f"    }} else if (!(v[2] >= {tiny}) || !(ts >= {tiny})) {{",
         f"      status = {mp}ERR_PARAM;", "    } else {",
         "      osc->off = v[0];", "      osc->deriv[0] = v[1];",
         f"      for (k = 1; k < {n.n_ref}; ++k) {{",
         "        osc->deriv[k] = osc->deriv[k - 1] * v[2];", "      }",
         f"      osc->rs = {sin}(v[2] * ts);", f"      osc->rc = {cos}(v[2] * ts);",
         f"      osc->unit[0] = {n.prec.lit(0.0)};", f"      osc->unit[1] = {n.prec.lit(1.0)};",
         "      osc->unit[2] = v[2];", "      osc->ts = ts;", "      osc->tick = 0U;",
         f"      osc->s = {n.prec.lit(0.0)};", f"      osc->c = {n.prec.lit(1.0)};",
         f"      if (({h}all_finite(osc->deriv, {n.n_ref}) == 0) || ({h}all_finite(&osc->rs, 1) == 0)) {{",
         f"        status = {mp}ERR_OVERFLOW;", "      } else {",
         f"        osc->ready = {READY:#x};", f"        status = {mp}OK;", "      }", "    }", "  }",
         "  return status;", "}", ""]
    L += [f"int {p}fw_sine_osc_next({o} *osc, {n.t('ref')} *ref)", "{",
          f"  {T} d[{mp}NREF];", f"  {T} s;", f"  {T} c;", f"  {T} g;", "  int status;",
          "  if ((osc == NULL) || (ref == NULL)) {", f"    status = {mp}ERR_NULL;",
          f"  }} else if (osc->ready != {READY:#x}) {{", f"    status = {mp}ERR_PARAM;", "  } else {",
          f"    status = {mp}OK;",
          f"    if ((osc->tick & {(1 << ANCHOR_BITS) - 1}U) == 0U) {{",
          "      /* the anchor: the exact phase of the tick-based reference */",
          f"      status = {p}ref_sine_ticks(&osc->tick, &osc->ts, osc->unit, d);",
          f"      if (status == {mp}OK) {{", "        osc->s = d[0];",
          "        osc->c = d[1] / osc->unit[2];", "      }", "    }",
          f"    if (status == {mp}OK) {{",
          f"      ref->{STEP_FIELDS[0]} = osc->off + (osc->deriv[0] * osc->s);"]
    for k in range(1, n.n_ref):
        sign, f = _phase(k)
        L.append(f"      ref->{STEP_FIELDS[k]} = {sign}(osc->deriv[{k}] * osc->{f});")
    L += ["      s = (osc->s * osc->rc) + (osc->c * osc->rs);",
          "      c = (osc->c * osc->rc) - (osc->s * osc->rs);",
          f"      g = {n.prec.lit(1.5)} - ({n.prec.lit(0.5)} * ((s * s) + (c * c)));",
          "      osc->s = s * g;", "      osc->c = c * g;", "      osc->tick = osc->tick + 1U;",
          "    }", "  }", "  return status;", "}", ""]
    return L
