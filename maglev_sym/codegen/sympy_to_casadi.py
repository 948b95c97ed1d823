"""Translate SymPy expressions into CasADi SX, refusing undeclared symbols.

Identical SymPy subtrees map to the same SX node (memoized), so CasADi sees
the sharing and common subexpressions are computed once in the generated C.  The
constructs translated are exactly the declared vocabulary
(:data:`maglev_sym.spec.vocabulary.VOCABULARY`, checked at import); anything else is
refused before any translation, naming the function and its controller.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import sympy as sp

from ..controllers import controllers
from ..spec.vocabulary import VOCABULARY, UnsupportedExpressionError, check_vocabulary
from .limits import limited_name

__all__ = ["to_casadi", "UndeclaredSymbolError", "build_casadi_function"]


class UndeclaredSymbolError(ValueError):
    """An expression uses a symbol that is not a declared input of the function."""


def int_power(base, n: int):
    if n == 0:
        return ca.SX(1.0)
    if n < 0:
        return 1.0 / int_power(base, -n)
    if n == 1:
        return base
    half = int_power(base, n // 2)
    sq = half * half
    return sq * base if n % 2 else sq


def to_casadi(expr: sp.Expr, symbols: Mapping[sp.Symbol, ca.SX], _memo=None) -> ca.SX:
    """Return the CasADi SX of ``expr`` with ``symbols`` mapping SymPy symbols to SX.

    Raises
    ------
    UndeclaredSymbolError
        If ``expr`` has a free symbol that is not a key of ``symbols``.
    UnsupportedExpressionError
        For a construct outside the declared vocabulary.
    """
    expr = sp.sympify(expr)
    missing = expr.free_symbols - set(symbols)
    if missing:
        raise UndeclaredSymbolError(
            f"expression uses undeclared symbol(s) {sorted(map(str, missing))}; "
            f"declared: {sorted(map(str, symbols))}")
    memo = {} if _memo is None else _memo
    return _tr(expr, symbols, memo)


def _tr(e, syms, memo):
    if e in memo:
        return memo[e]
    out = _translate(e, syms, memo)
    memo[e] = out
    return out


def _translate(e, syms, memo):
    tr = lambda a: _tr(a, syms, memo)  # noqa: E731
    if e.is_Symbol:
        return syms[e]
    if e.is_Number or e in (sp.pi, sp.E):
        return ca.SX(float(e))
    if e is sp.true:
        return ca.SX(1.0)
    if e is sp.false:
        return ca.SX(0.0)
    if isinstance(e, sp.Add):
        acc = tr(e.args[0])
        for a in e.args[1:]:
            acc = acc + tr(a)
        return acc
    if isinstance(e, sp.Mul):
        num, den = [], []
        for a in e.args:
            if isinstance(a, sp.Pow) and a.exp.is_Integer and a.exp < 0:
                den.append(sp.Pow(a.base, -a.exp))
            else:
                num.append(a)
        acc = tr(num[0]) if num else ca.SX(1.0)
        for a in num[1:]:
            acc = acc * tr(a)
        if den:
            d = tr(den[0])
            for a in den[1:]:
                d = d * tr(a)
            acc = acc / d
        return acc
    if isinstance(e, sp.Pow):
        b, x = e.args
        if x.is_Integer:
            return int_power(tr(b), int(x))
        if x == sp.Rational(1, 2):
            return ca.sqrt(tr(b))
        if x == -sp.Rational(1, 2):
            return 1.0 / ca.sqrt(tr(b))
        if x.is_Rational and x.q == 2:
            return int_power(ca.sqrt(tr(b)), int(x.p))
    g = _FUNCTIONS.get(type(e))
    if g is not None:
        return g(*[tr(a) for a in e.args])
    if isinstance(e, (sp.Min, sp.Max)):
        g = ca.fmin if isinstance(e, sp.Min) else ca.fmax
        args = list(e.args)
        acc = tr(args[0])
        for a in args[1:]:
            acc = g(acc, tr(a))
        return acc
    if isinstance(e, sp.Piecewise):
        pieces = list(e.args)
        expr_last, cond_last = pieces[-1]
        if cond_last is not sp.true:
            raise UnsupportedExpressionError("Piecewise without an otherwise branch")
        acc = tr(expr_last)
        for ex, cond in reversed(pieces[:-1]):
            acc = ca.if_else(tr(cond), tr(ex), acc)
        return acc
    check_vocabulary([e], "expression")  # raises, naming the construct
    raise AssertionError(f"{type(e).__name__} is in the vocabulary but not translated")


#: the functions and relations of the vocabulary, by SymPy class (Add, Mul, Pow, Min,
#: Max and Piecewise are translated above)
_FUNCTIONS = {sp.sin: ca.sin, sp.cos: ca.cos, sp.Abs: ca.fabs, sp.sign: ca.sign,
              sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
              sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b}
_TRANSLATED = {sp.Add, sp.Mul, sp.Pow, sp.Min, sp.Max, sp.Piecewise, *_FUNCTIONS}
if _TRANSLATED != {w.cls for w in VOCABULARY}:  # the dispatch is the declaration
    raise ImportError("sympy_to_casadi translates "
                      f"{sorted(c.__name__ for c in _TRANSLATED)}, the vocabulary declares "
                      f"{sorted(w.cls.__name__ for w in VOCABULARY)}")


def _owner(spec) -> str:
    """``controller 'c' (function 'stage_c')`` for a controller's function, else
    ``function 'name'``: who an unsupported expression of ``spec`` belongs to."""
    for c in controllers().values():
        if spec.name in (c.name, c.certificate_name, f"stage_{c.name}", limited_name(c.name)):
            return f"controller {c.name!r} (function {spec.name!r})"
    return f"function {spec.name!r}"


def build_casadi_function(spec) -> ca.Function:
    """The *derive -> CasADi* step: one SX function ``(args...) -> [outputs; aux]``."""
    check_vocabulary(spec.all_exprs(), _owner(spec))
    inputs, symbols = [], {}
    for kind in spec.arg_kinds():
        v = ca.SX.sym(kind.name, len(kind.symbols))
        inputs.append(v)
        for i, s in enumerate(kind.symbols):
            symbols[s] = v[i]
    memo: dict = {}
    outs = [to_casadi(e, symbols, memo) for e in spec.all_exprs()]
    out = ca.cse(ca.vertcat(*outs))
    return ca.Function(spec.name, inputs, [out], [k.name for k in spec.arg_kinds()], ["out"])
