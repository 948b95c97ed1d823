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
    """The C of the oscillator's init and next (the source's macros: ready, anchor mask)."""
    T, p, mp, h, o = n.T, n.p, n.mp, n.h, n.t("sine_osc")
    tiny = "DBL_MIN" if T == "double" else "FLT_MIN"
    sin, cos = n.prec.fn("sin"), n.prec.fn("cos")
    L = [f"int {p}fw_sine_osc_init({o} *osc, const {n.t('sine')} *sine, {T} ts)", "{",
         "  int status;",
         "  if ((osc == NULL) || (sine == NULL)) {", f"    status = {mp}ERR_NULL;", "  } else {",
         f"    {T} sinev[3];", "    osc->ready = 0;", "    sinev[0] = sine->c;",
         "    sinev[1] = sine->a;", "    sinev[2] = sine->w;",
         f"    if (({h}all_finite(sinev, 3) == 0) || ({h}all_finite(&ts, 1) == 0)) {{",
         f"      status = {mp}ERR_NONFINITE;",
         f"    }} else if (!(sinev[2] >= {tiny}) || !(ts >= {tiny})) {{",
         f"      status = {mp}ERR_PARAM;", "    } else {", "      int i;",
         "      osc->off = sinev[0];", "      osc->deriv[0] = sinev[1];",
         f"      for (i = 1; i < {mp}NREF; ++i) {{",
         "        osc->deriv[i] = osc->deriv[i - 1] * sinev[2];", "      }",
         f"      osc->rs = {sin}(sinev[2] * ts);", f"      osc->rc = {cos}(sinev[2] * ts);",
         f"      osc->unit[0] = {n.prec.lit(0.0)};", f"      osc->unit[1] = {n.prec.lit(1.0)};",
         "      osc->unit[2] = sinev[2];", "      osc->ts = ts;", "      osc->tick = 0U;",
         f"      osc->s = {n.prec.lit(0.0)};", f"      osc->c = {n.prec.lit(1.0)};",
         f"      if (({h}all_finite(osc->deriv, {mp}NREF) == 0) || ({h}all_finite(&osc->rs, 1) == 0)) {{",
         f"        status = {mp}ERR_OVERFLOW;", "      } else {",
         f"        osc->ready = {n.ready};", f"        status = {mp}OK;", "      }", "    }", "  }",
         "  return status;", "}", ""]
    L += [f"int {p}fw_sine_osc_next({o} *osc, {n.t('ref')} *ref)", "{", "  int status;",
          "  if ((osc == NULL) || (ref == NULL)) {", f"    status = {mp}ERR_NULL;",
          f"  }} else if (osc->ready != {n.ready}) {{", f"    status = {mp}ERR_PARAM;", "  } else {",
          f"    status = {mp}OK;",
          f"    if ((osc->tick & {n.H}ANCHOR_MASK) == 0U) {{",
          f"      {T} anchor[{mp}NREF];",
          "      /* the anchor: the exact phase of the tick-based reference */",
          f"      status = {p}ref_sine_ticks(&osc->tick, &osc->ts, osc->unit, anchor);",
          f"      if (status == {mp}OK) {{", "        osc->s = anchor[0];",
          "        osc->c = anchor[1] / osc->unit[2];", "      }", "    }",
          f"    if (status == {mp}OK) {{", f"      {T} snext;", f"      {T} cnext;",
          f"      {T} newton;",
          f"      ref->{STEP_FIELDS[0]} = osc->off + (osc->deriv[0] * osc->s);"]
    for k in range(1, n.n_ref):
        sign, f = _phase(k)
        L.append(f"      ref->{STEP_FIELDS[k]} = {sign}(osc->deriv[{k}] * osc->{f});")
    L += ["      snext = (osc->s * osc->rc) + (osc->c * osc->rs);",
          "      cnext = (osc->c * osc->rc) - (osc->s * osc->rs);",
          f"      newton = {n.prec.lit(1.5)} - ({n.prec.lit(0.5)} * ((snext * snext) + (cnext * cnext)));",
          "      osc->s = snext * newton;", "      osc->c = cnext * newton;",
          "      osc->tick = osc->tick + 1U;", "    }", "  }", "  return status;", "}", ""]
    return L
