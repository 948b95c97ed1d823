"""The tick-count time entry points ``<prefix>ref_<name>_ticks`` (printed from the registry).

``int <prefix>ref_<name>_ticks(const uint32_t *ticks, const T *tick, const T *refp, T *out)``
evaluates ``<prefix>ref_<name>`` at t = ticks * tick without ever forming t in ``T``: a
float time freezes (at t = 86,400 s, t + 0.001f == t).  The time is formed as an
unevaluated sum of two ``T`` (a "double-float" in the float API: every product by Dekker's
exact two-product with Veltkamp's split, every sum by Knuth's two-sum, so no ``double`` on
the Cortex-M4F), then reduced by the exact symmetries the reference declares
(:class:`maglev_sym.references.Reference`: ``instants`` -- the time origin moves to the
first one; ``period`` -- t modulo the period, itself formed as a double-float), and only
the reduced time is rounded to ``T``.  Both symmetries are proved with SymPy at generation
(:func:`maglev_sym.references.check_time_reduction`).

Error bound (float API, u = 2^-24): the reduced time r has |r - r*| <= u |r| + |t| 2^-44
+ n P 2^-45 where n is the number of periods removed, so the phase error of a periodic
reference is at most 2 pi (u + n 2^-44); the rest is the float kernel's error at a time
within one period of 0.  The periodic reduction needs n < 2^48 (at most three passes of
up to 2^24 periods) and every split operand below ``T_MAX / 2^14``; beyond, the time cannot
be represented and the status is ``ERR_OVERFLOW``, nothing written.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..references import REFERENCES, TICK, check_time_reduction

__all__ = ["tick_functions", "tick_helpers", "render_tick_wrapper", "tick_prototype",
           "period_monomial", "TICK"]

#: Veltkamp's splitter 2^ceil(p/2) + 1 and the largest magnitude it may split
_SPLIT = {"double": ("134217729.0", "(DBL_MAX / 268435456.0)"),
          "float": ("4097.0f", "(FLT_MAX / 16384.0f)")}


def tick_functions(specs) -> list:
    """The references with a ``ref_<name>`` function in ``specs``, in registry order."""
    names = {s.name for s in specs}
    return [r for r in REFERENCES.values() if f"ref_{r.name}" in names]


@cache
def period_monomial(ref) -> tuple[sp.Expr, int, int]:
    """The declared period as ``(C, field index, +1 or -1)``: P = C * v[i]^e.

    Raises NotImplementedError for any other form (the double-float evaluation of P is
    printed for this form only).
    """
    P = sp.sympify(ref.period())
    syms = ref.vector.symbols
    for i, s in enumerate(syms):
        for e in (1, -1):
            c = sp.simplify(P / s**e)
            if not c.free_symbols and c.is_positive:
                return c, i, e
    raise NotImplementedError(f"reference {ref.name}: period {P} is not C * field^(+-1)")


def _two_float(c: sp.Expr, prec) -> tuple[str, str]:
    """The exact constant ``c`` as an unevaluated sum hi + lo of two numbers of the precision."""
    import numpy as np

    exact = sp.Float(sp.N(c, 80), 80)
    rnd = (lambda v: float(np.float32(float(v)))) if prec.ctype == "float" else float
    hi = rnd(exact)
    lo = rnd(exact - sp.Float(hi, 80))
    return prec.lit(hi), prec.lit(lo)


def tick_prototype(ref, tg) -> str:
    T = tg.T
    return (f"int {tg.prefix}ref_{ref.name}_ticks(const uint32_t *ticks, const {T} *tick, "
            f"const {T} *refp, {T} *out)")


def tick_helpers(tg) -> str:
    """Static helpers in ``T``: exact two-sum and two-product (Dekker, Veltkamp split), the
    double-``T`` sum, the tick time and the reduction modulo a double-``T`` period."""
    banner = f"/* ---- double-{tg.T} arithmetic of the *_ticks entry points (no wider type) ---- */"
    parts = (_c_two_sum(tg), _c_two_prod(tg), _c_dd_add(tg), _c_tick_time(tg),
             _c_reduce_period(tg))
    return "\n" + banner + "\n" + "\n\n".join(parts) + "\n"


def _c_two_sum(tg) -> str:
    """Knuth's two-sum: ``s + e == a + b`` exactly."""
    T, h = tg.T, tg.prefix
    return f"""/* s + e == a + b exactly (Knuth's two-sum) */
static void {h}two_sum({T} a, {T} b, {T} *s, {T} *e)
{{
  const {T} x = a + b;
  const {T} bv = x - a;
  *s = x;
  *e = (a - (x - bv)) + (b - bv);
}}"""


def _c_two_prod(tg) -> str:
    """Dekker's two-product with Veltkamp's split: ``p + e == a * b`` exactly, or 0."""
    T, h, prec = tg.T, tg.prefix, tg.prec
    splitter, smax = _SPLIT["double" if T == "double" else "float"]
    fabs = prec.fn("fabs")
    z = prec.lit(0.0)
    return f"""/* p + e == a * b exactly (Dekker with Veltkamp's split); returns 0 (p = e = 0) if |a| or
 * |b| is too large to split without overflow */
static int {h}two_prod({T} a, {T} b, {T} *p, {T} *e)
{{
  int ok = 0;
  *p = {z};
  *e = {z};
  if (({fabs}(a) <= {smax}) && ({fabs}(b) <= {smax})) {{
    const {T} ca = {splitter} * a;
    const {T} cb = {splitter} * b;
    const {T} ah = ca - (ca - a);
    const {T} bh = cb - (cb - b);
    const {T} al = a - ah;
    const {T} bl = b - bh;
    const {T} x = a * b;
    *p = x;
    *e = (((ah * bh) - x) + (ah * bl) + (al * bh)) + (al * bl);
    ok = 1;
  }}
  return ok;
}}"""


def _c_dd_add(tg) -> str:
    """The double-``T`` sum ``(hi, lo) += (bh, bl)``, renormalised."""
    T, h = tg.T, tg.prefix
    return f"""/* (hi, lo) += (bh, bl), renormalised */
static void {h}dd_add({T} *hi, {T} *lo, {T} bh, {T} bl)
{{
  {T} s;
  {T} e;
  {h}two_sum(*hi, bh, &s, &e);
  e = e + (*lo + bl);
  *hi = s + e;
  *lo = e - (*hi - s);
}}"""


def _c_tick_time(tg) -> str:
    """The tick time ``(th, tl) = ticks * tick`` in double-``T``, exactly."""
    T, h = tg.T, tg.prefix
    return f"""/* (th, tl) = ticks * tick: (ticks & 0xFFFF0000) * tick + (ticks & 0xFFFF) * tick, each a
 * 16-bit integer (exact in {T}) times tick, each product exact; 0 if tick is too large */
static int {h}tick_time(const uint32_t *ticks, {T} tick, {T} *th, {T} *tl)
{{
  const uint32_t khi = ticks[0] & 0xFFFF0000U;
  const uint32_t klo = ticks[0] & 0xFFFFU;
  {T} a;
  {T} b;
  int ok = {h}two_prod(({T})khi, tick, th, tl);
  if ({h}two_prod(({T})klo, tick, &a, &b) == 0) {{
    ok = 0;
  }}
  {h}dd_add(th, tl, a, b);
  return ok;
}}"""


def _c_reduce_period(tg) -> str:
    """The reduction of a double-``T`` time modulo a double-``T`` period."""
    T, h, prec = tg.T, tg.prefix, tg.prec
    fabs = prec.fn("fabs")
    z = prec.lit(0.0)
    return f"""/* (th, tl) -= n (ph + pl), n an integer below 2^24 per pass (n ph exact), at most three
 * passes: the time stays congruent to itself modulo the period, and ends within one period
 * of 0; 0 if it does not (more than 2^48 periods) */
static int {h}reduce_period({T} *th, {T} *tl, {T} ph, {T} pl)
{{
  int ok = 1;
  int pass;
  for (pass = 0; pass < 3; ++pass) {{
    if ((ok == 1) && ({fabs}(*th) >= ph)) {{
      {T} q = *th / ph;
      {T} a;
      {T} b;
      if ({fabs}(q) < {prec.lit(2.0 ** 23)}) {{
        const long nq = (long)q;
        q = ({T})nq;
      }}
      if ({h}two_prod(q, ph, &a, &b) == 0) {{
        ok = 0;
      }}
      {h}dd_add(th, tl, -a, -b);
      {h}dd_add(th, tl, -(q * pl), {z});
    }}
  }}
  if (!({fabs}(*th) <= ({prec.lit(2.0)} * ph))) {{
    ok = 0;
  }}
  return ok;
}}"""


@cache
def _proved_time_reduction(ref) -> bool:
    """:func:`check_time_reduction` once per reference object and process (the proof
    depends on the declaration only; every plant and precision shares it)."""
    check_time_reduction(ref)
    return True


def render_tick_wrapper(ref, tg) -> str:
    """C source of ``<prefix>ref_<name>_ticks`` for ``ref`` in the target's precision."""
    _proved_time_reduction(ref)  # the reduction must be an exact symmetry of the reference
    T, h, prec = tg.T, tg.prefix, tg.prec
    vec = ref.vector
    n = f"{tg.mp}N{vec.name.upper()}"
    nt = f"{tg.mp}NTICK"
    z = prec.lit(0.0)
    tmax = "DBL_MAX" if T == "double" else "FLT_MAX"
    fabs = prec.fn("fabs")
    fin = [f"({h}all_finite(tick, {nt}) == 0)", f"({h}all_finite(refp, {n}) == 0)"]
    par = [f"({h}valid_tick(tick) == 0)"] + ([f"({h}valid_{vec.name}(refp) == 0)"]
                                              if vec.validated else [])
    par_c = " || ".join(par) if len(par) > 1 else par[0][1:-1]
    how = ([f"time origin moved to {ref.instants[0]}"] if ref.instants else []) + (
        [f"t modulo the period {ref.period()}"] if ref.period is not None else [])
    L = [f"/* {h}ref_{ref.name} at t = ticks[0] * tick[0] s, t formed and reduced in "
         f"double-{T}", f" * ({'; '.join(how) or 'no reduction'}) */",
         tick_prototype(ref, tg), "{", "  int status;",
         "  if ((ticks == NULL) || (tick == NULL) || (refp == NULL) || (out == NULL)) {",
         f"    status = {tg.st('ERR_NULL')};",
         f"  }} else if ({' || '.join(fin)}) {{",
         f"    status = {tg.st('ERR_NONFINITE')};",
         f"  }} else if ({par_c}) {{",
         f"    status = {tg.st('ERR_PARAM')};",
         "  } else {",
         f"    {T} p[{n}];",
         f"    {T} th;", f"    {T} tl;",
         "    int i;",
         "    int ok;",
         f"    for (i = 0; i < {n}; ++i) {{", "      p[i] = refp[i];", "    }",
         f"    ok = {h}tick_time(ticks, tick[0], &th, &tl);"]
    if ref.instants:
        o = vec.index(ref.instants[0])
        L += [f"    /* time origin: {ref.instants[0]}; every instant moves with it */",
              f"    {h}dd_add(&th, &tl, -refp[{o}], {z});"]
        for name in ref.instants[1:]:
            j = vec.index(name)
            L.append(f"    p[{j}] = refp[{j}] - refp[{o}];")
        L.append(f"    p[{o}] = {z};")
        L += ["    for (i = 0; i < " + n + "; ++i) {",
              f"      if (!({fabs}(p[i]) <= {tmax})) {{", "        ok = 0;", "      }",
              "    }"]
    if ref.period is not None:
        c, j, e = period_monomial(ref)
        chi, clo = _two_float(c, prec)
        L += [f"    /* the period |P| = |{ref.period()}| as double-{T} (ph, pl), formed only when",
              "     * t spans it (so never divided by 0) */"]
        if e == -1:
            L += [f"    if (({fabs}(th) * {fabs}(refp[{j}])) >= {chi}) {{",
                  f"      const {T} va = {fabs}(refp[{j}]);",
                  f"      const {T} ph = {chi} / va;", f"      {T} a;", f"      {T} b;",
                  "      /* pl = (C - ph |v|) / |v|, ph |v| exact */",
                  f"      if ({h}two_prod(ph, va, &a, &b) == 0) {{", "        ok = 0;",
                  "      }",
                  f"      if ({h}reduce_period(&th, &tl, ph, ((({chi} - a) - b) + {clo}) / va) "
                  "== 0) {", "        ok = 0;", "      }", "    }"]
        else:
            L += [f"    if ({fabs}(th) >= ({chi} * {fabs}(refp[{j}]))) {{",
                  f"      const {T} va = {fabs}(refp[{j}]);", f"      {T} ph;", f"      {T} pl;",
                  f"      if ({h}two_prod({chi}, va, &ph, &pl) == 0) {{", "        ok = 0;",
                  "      }",
                  f"      if ({h}reduce_period(&th, &tl, ph, pl + ({clo} * va)) == 0) {{",
                  "        ok = 0;", "      }", "    }"]
    L += [f"    if ((ok == 0) || !({fabs}(th) <= {tmax})) {{",
          f"      status = {tg.st('ERR_OVERFLOW')};",
          "    } else {",
          f"      {T} tr[{tg.mp}NT];",
          "      tr[0] = th + tl;",
          f"      status = {h}ref_{ref.name}(tr, p, out);",
          "    }", "  }", "  return status;", "}", ""]
    return "\n".join(L)
