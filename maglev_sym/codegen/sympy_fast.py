"""SymPy operations of the generator, faster than SymPy's own, with the same results.

The generated files carry the ``srepr`` hash of every expression, so whatever is built here
must be the very tree (and text) SymPy builds; ``make check-generated`` (and
tests/test_perf2_sympy_fast.py on small cases) compare them.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.repr import ReprPrinter

__all__ = ["rename", "substitute", "MemoReprPrinter"]


def rename(expr: sp.Expr, mapping: dict) -> sp.Expr:
    """``expr`` with symbols renamed, as ``expr.subs(mapping)`` gives it, faster.

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    mapping : dict
        Symbol -> symbol with the same assumptions (``ctrl_plant_symbols``).

    Returns
    -------
    sympy.Expr
        Every node that contains a renamed symbol is rebuilt from its renamed arguments
        with evaluation (as ``subs`` rebuilds it), except ``Min``/``Max``: their
        arguments are only put in canonical order, since re-comparing renamed arguments
        (same assumptions) cannot find what the first evaluation did not.
    """
    return substitute(expr, mapping)


def substitute(expr: sp.Expr, mapping: dict) -> sp.Expr:
    """``expr.xreplace(mapping)``, faster: every node that contains a replaced subtree is
    rebuilt from its new arguments with evaluation, except ``Min``/``Max``, rebuilt
    unevaluated (the same function; SymPy's evaluation of them, which compares every pair
    of arguments, is what makes ``xreplace`` slow, and could only drop an argument).

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    mapping : dict
        Subtree -> its replacement (the current as ``k G`` in the regular form).

    Returns
    -------
    sympy.Expr
        The expression with every occurrence of a key replaced.
    """
    memo: dict = {}

    def go(e):
        r = memo.get(e)
        if r is None:
            if e in mapping:
                r = mapping[e]
            elif not e.args:
                r = e
            else:
                args = [go(a) for a in e.args]
                if all(a is b for a, b in zip(args, e.args)):
                    r = e
                elif isinstance(e, (sp.Min, sp.Max)):
                    r = e.func(*args, evaluate=False)
                else:
                    r = e.func(*args)
            memo[e] = r
        return r

    return go(sp.sympify(expr))


class MemoReprPrinter(ReprPrinter):
    """``sp.srepr`` that prints each distinct subtree once (the same text).

    The functions of a plant share most of their subtrees (the law in the controller, its
    stage and its certificate; the stages' plant terms), and ``srepr`` orders the terms of
    every ``Add`` and ``Mul`` it prints: remembering the printed text of each compound
    node (by type and value: equal SymPy trees print the same) does that once.
    """

    def __init__(self):
        super().__init__()
        self._memo: dict = {}

    def _print(self, expr, **kwargs) -> str:
        if kwargs or not isinstance(expr, sp.Basic) or not expr.args:
            return super()._print(expr, **kwargs)
        key = (type(expr), expr)
        text = self._memo.get(key)
        if text is None:
            text = self._memo[key] = super()._print(expr)
        return text
