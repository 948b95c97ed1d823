"""The precision symbols of the declared constraints, and their C printing.

The constraints of a :class:`~maglev_sym.spec.vectors.Vector` are SymPy relations that may
use :data:`REL_TOL` (a relative tolerance), :data:`REAL_MIN` and :data:`REAL_MAX` (the
smallest positive normal and the largest finite number of the precision); a field's
sign constraint is ``x > 0`` (a positive *normal* number) or ``x >= 0`` (0, or a
positive normal number: :func:`sign_relation`).  This module evaluates those meanings
and prints relations as C (the validators of the generated API).
"""

from __future__ import annotations

import sys

import sympy as sp

__all__ = ["REL_TOL", "REL_TOL_VALUE", "REL_TOL_FLOAT", "REAL_MIN", "REAL_MAX", "REAL_LIMITS",
           "C_LIMITS", "PRECISION_SYMBOLS", "is_positivity", "is_nonnegativity",
           "sign_relation", "c_doc", "c_relation", "c_expr", "c_range_helpers"]

#: symbol of the relative tolerance of a constraint that must hold with equality in
#: floating point (the paper's gains meet alpha*K >= 2*beta with equality)
REL_TOL = sp.Symbol("rel_tol", positive=True)
#: its value in double and in single precision
REL_TOL_VALUE = {"double": 1e-12, "float": 1e-6}
REL_TOL_FLOAT = REL_TOL_VALUE["float"]
#: the smallest positive normal and the largest finite number of the precision a constraint
#: is evaluated in (C: DBL_MIN / DBL_MAX or FLT_MIN / FLT_MAX of <float.h>; Python: double)
REAL_MIN = sp.Symbol("REAL_MIN", positive=True)
REAL_MAX = sp.Symbol("REAL_MAX", positive=True)
REAL_LIMITS = {"double": (sys.float_info.min, sys.float_info.max),
               "float": (1.1754943508222875e-38, 3.4028234663852886e38)}
C_LIMITS = {"double": ("DBL_MIN", "DBL_MAX"), "float": ("FLT_MIN", "FLT_MAX")}
PRECISION_SYMBOLS = {REL_TOL, REAL_MIN, REAL_MAX}


def c_range_helpers(prec, h: str) -> str:
    """C source of ``<h>all_finite`` and ``<h>all_positive`` (positive *normal*) for type T.

    ``all_finite`` tests the bit pattern (exponent field all ones: infinity or NaN),
    copied by ``memcpy`` into an unsigned integer of the same width: integer operations
    only, so no compiler can turn it into a floating-point comparison.  GCC 12 at -O2
    vectorised the former ``isfinite()`` loop into packed ordered compares, which raise
    FE_INVALID on a quiet NaN (docs/C_CONTRACT.md); the integer test is also immune to
    fast-math (which the sources refuse anyway).  The source needs ``<stdint.h>`` and
    ``<string.h>`` and IEEE 754 binary64 / binary32 types (a build requirement of the
    library, docs/C_CONTRACT.md).  ``all_positive`` is called on finite vectors only.
    """
    T = prec.ctype
    dbl = T == "double"
    lo = C_LIMITS["double" if dbl else "float"][0]
    U, mask, fmt = (("uint64_t", "0x7FF0000000000000ULL", "binary64") if dbl else
                    ("uint32_t", "0x7F800000U", "binary32"))
    return f"""
/* infinity or NaN <=> exponent field all ones (IEEE 754 {fmt}, a build requirement):
   an integer test of the bit pattern, which no compiler turns into a floating-point
   compare (GCC vectorised isfinite() into packed ordered compares, raising FE_INVALID
   on a quiet NaN) */
static int {h}all_finite(const {T} *v, int n)
{{
  const {U} exponent = {mask}; /* the exponent field */
  int i;
  int ok = 1;
  for (i = 0; i < n; ++i) {{
    {U} bits;
    (void)memcpy(&bits, &v[i], sizeof(bits));
    if ((bits & exponent) == exponent) {{
      ok = 0;
    }}
  }}
  return ok;
}}

/* every element a positive normal number (a subnormal parameter is invalid) */
static int {h}all_positive(const {T} *v, int n)
{{
  int i;
  int ok = 1;
  for (i = 0; i < n; ++i) {{
    if (!(v[i] >= {lo})) {{
      ok = 0;
    }}
  }}
  return ok;
}}
"""


def is_positivity(rel, symbols) -> bool:
    """Whether ``rel`` is ``x > 0`` of a symbol ``x`` of ``symbols``."""
    return (isinstance(rel, sp.StrictGreaterThan) and rel.lhs in symbols and rel.rhs == 0)


def is_nonnegativity(rel, symbols) -> bool:
    """Whether ``rel`` is ``x >= 0`` of a symbol ``x`` of ``symbols``."""
    return (isinstance(rel, sp.GreaterThan) and rel.lhs in symbols and rel.rhs == 0)


def sign_relation(rel, symbols):
    """The relation as evaluated: ``x > 0`` is ``x >= REAL_MIN`` (a positive normal
    number), ``x >= 0`` is ``(x >= 0 and x <= 0) or x >= REAL_MIN`` (0, or a positive
    normal number: no subnormal; -0 is 0); any other relation is itself."""
    if is_positivity(rel, symbols):
        return sp.GreaterThan(rel.lhs, REAL_MIN)
    if is_nonnegativity(rel, symbols):
        x = rel.lhs
        return sp.Or(sp.And(sp.GreaterThan(x, 0), sp.LessThan(x, 0)), sp.GreaterThan(x, REAL_MIN))
    return rel


def c_doc(rel, symbols, lo: str) -> str:
    """A constraint as the validator's comment shows it."""
    if is_positivity(rel, symbols):
        return f"{rel.lhs} >= {lo}"
    if is_nonnegativity(rel, symbols):
        return f"{rel.lhs} = 0 or {rel.lhs} >= {lo}"
    return str(rel)


_REL_OPS = {sp.StrictGreaterThan: ">", sp.GreaterThan: ">=", sp.StrictLessThan: "<",
            sp.LessThan: "<="}


def c_relation(rel, symbols, arg: str, prec, limits=("DBL_MIN", "DBL_MAX")) -> str:
    """Print a relation between rational expressions as fully parenthesised C."""
    for cls, op in _REL_OPS.items():
        if isinstance(rel, cls):
            return (f"({c_expr(rel.lhs, symbols, arg, prec, limits)} {op} "
                    f"{c_expr(rel.rhs, symbols, arg, prec, limits)})")
    if isinstance(rel, (sp.And, sp.Or)):
        op = " && " if isinstance(rel, sp.And) else " || "
        args = sorted(rel.args, key=sp.default_sort_key) if isinstance(rel, sp.Or) else rel.args
        return "(" + op.join(c_relation(a, symbols, arg, prec, limits) for a in args) + ")"
    raise NotImplementedError(f"cannot print constraint {rel} in C")


def c_expr(e, symbols, arg, prec, limits=("DBL_MIN", "DBL_MAX")) -> str:
    """Print a rational expression of ``symbols`` as fully parenthesised C (``arg[i]``)."""
    e = sp.sympify(e)
    if e == REL_TOL:
        raise AssertionError("substitute REL_TOL before printing")
    if e == REAL_MIN:
        return limits[0]
    if e == REAL_MAX:
        return limits[1]
    if e.is_Symbol:
        return f"{arg}[{symbols.index(e)}]"
    if e.is_Number:
        return prec.lit(float(e))
    if isinstance(e, sp.Add):
        terms = sorted(e.args, key=lambda a: not a.is_Number)
        acc = c_expr(terms[0], symbols, arg, prec, limits)
        for a in terms[1:]:
            c, rest = a.as_coeff_Mul()
            if c < 0:
                acc = f"({acc} - {c_expr(-a, symbols, arg, prec, limits)})"
            else:
                acc = f"({acc} + {c_expr(a, symbols, arg, prec, limits)})"
        return acc
    num, den = sp.fraction(e)
    if den != 1:
        return f"({c_expr(num, symbols, arg, prec, limits)} / {c_expr(den, symbols, arg, prec, limits)})"
    if isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp > 1:
        acc = c_expr(e.base, symbols, arg, prec, limits)
        base = acc
        for _ in range(int(e.exp) - 1):
            acc = f"({acc} * {base})"
        return acc
    if isinstance(e, sp.Mul):
        args = sorted(e.args, key=lambda a: (not a.is_Number, _order(a, symbols)))
        acc = c_expr(args[0], symbols, arg, prec, limits)
        for a in args[1:]:
            acc = f"({acc} * {c_expr(a, symbols, arg, prec, limits)})"
        return acc
    raise NotImplementedError(f"cannot print {e} in a C constraint")


def _order(a, symbols) -> int:
    return symbols.index(a) if a in symbols else len(symbols)
