"""The SymPy vocabulary of the generated code, declared once.

Every expression that becomes C -- a plant's vector field, a reference, a controller's law,
certificate and state dynamics -- may use only the SymPy constructs listed in
:data:`VOCABULARY`.  Each is supported by every stage that reads the expressions: the
translation to CasADi (:mod:`maglev_sym.codegen.sympy_to_casadi`, whose dispatch table
is checked against this list), the C printer, the Python twin (``lambdify``), the parity
tests' rounding-scale evaluator (``tests/tolerances.py``) and the float running-error
evaluator of the embedded checks.  Anything else is refused *before* code generation,
naming the construct and its owner (:func:`check_vocabulary`); a controller's law is
checked when it is derived (:meth:`maglev_sym.controllers.base.Controller.derive`).

Heaviside and DiracDelta are what SymPy returns for the derivative of ``Max``/``Min``,
``sign`` or ``Piecewise``: they are refused, not rewritten, because the derivative does
not exist at the switch and its value there is the author's choice; write it out, e.g.
``d/dx Max(0, x)`` as ``(1 + sign(x)) / 2`` (1/2 at 0) or ``Piecewise((1, x > 0), (0, True))``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import sympy as sp

__all__ = ["Word", "VOCABULARY", "ATOMS", "UnsupportedExpressionError", "unsupported",
           "check_vocabulary", "supported_text"]


@dataclass(frozen=True)
class Word:
    """One supported SymPy construct: its class, its name and the condition on its use."""

    name: str
    cls: type
    note: str = ""


#: the supported constructs, in the order the documentation lists them
VOCABULARY: tuple[Word, ...] = (
    Word("Add", sp.Add, "a + b, a - b"),
    Word("Mul", sp.Mul, "a * b, a / b"),
    Word("Pow", sp.Pow, "an integer or half-integer exponent: x**3, 1/x, sqrt(x), x**(3/2)"),
    Word("sin", sp.sin), Word("cos", sp.cos),
    Word("Abs", sp.Abs), Word("sign", sp.sign, "sign(0) = 0"),
    Word("Min", sp.Min), Word("Max", sp.Max),
    Word("Piecewise", sp.Piecewise, "its last branch unconditional (True); conditions "
         "<, <=, >, >= of supported expressions"),
    Word("<", sp.StrictLessThan, "in a Piecewise condition"),
    Word("<=", sp.LessThan, "in a Piecewise condition"),
    Word(">", sp.StrictGreaterThan, "in a Piecewise condition"),
    Word(">=", sp.GreaterThan, "in a Piecewise condition"),
)
#: leaves: symbols, numbers, pi, E and the Booleans of a Piecewise condition
ATOMS = "symbols, numbers, pi, E, True, False"

_HINTS = {
    "Heaviside": " (SymPy's derivative of Max, Min or Piecewise: write the step out, e.g. "
                 "d/dx Max(0, x) as (1 + sign(x))/2, choosing its value at 0)",
    "DiracDelta": " (SymPy's derivative of sign or of a step: the law is not "
                  "differentiable there; write the derivative out where it exists)",
    "Derivative": " (an unevaluated derivative: call .doit() or differentiate by hand)",
}
_CLASSES = tuple(w.cls for w in VOCABULARY)


class UnsupportedExpressionError(ValueError):
    """An expression uses a SymPy construct outside :data:`VOCABULARY`."""


def supported_text() -> str:
    """The vocabulary as one line (for error messages)."""
    return ", ".join(w.name for w in VOCABULARY) + f"; leaves: {ATOMS}"


def _leaf(e) -> bool:
    return e.is_Symbol or e.is_Number or e in (sp.pi, sp.E, sp.true, sp.false)


def _problem(e) -> str | None:
    """Why the node ``e`` itself (not its arguments) is outside the vocabulary, or None."""
    if _leaf(e):
        return None
    if not isinstance(e, _CLASSES):
        name = type(e).__name__
        return f"{name} is not supported{_HINTS.get(name, '')}"
    if isinstance(e, sp.Pow):
        x = e.exp
        if not (x.is_Integer or (x.is_Rational and x.q == 2)):
            return f"Pow with exponent {x} is not supported (integer or half-integer only)"
    if isinstance(e, sp.Piecewise) and e.args[-1].cond is not sp.true:
        return "a Piecewise without an unconditional last branch is not supported"
    return None


def unsupported(exprs: Iterable[sp.Basic]) -> list[tuple[sp.Basic, str]]:
    """``[(node, reason)]`` for every unsupported node of ``exprs`` (each once).

    The expressions are walked as a DAG (a subtree shared by many outputs is visited
    once), so the check costs a fraction of the derivation it guards.
    """
    seen: set = set()
    bad = []
    stack = [sp.sympify(e) for e in exprs]
    while stack:
        e = stack.pop()
        if e in seen:
            continue
        seen.add(e)
        reason = _problem(e)
        if reason is not None:
            bad.append((e, reason))
        elif isinstance(e, sp.Piecewise):
            stack.extend(x for pair in e.args for x in pair)  # (expr, cond) pairs
        elif not _leaf(e):
            stack.extend(e.args)
    return bad


def check_vocabulary(exprs: Iterable[sp.Basic], owner: str) -> None:
    """Raise :class:`UnsupportedExpressionError` if ``exprs`` leave the vocabulary.

    Parameters
    ----------
    exprs : iterable of sympy.Basic
    owner : str
        What the expressions belong to, for the message (``controller 'cascade'``).

    Raises
    ------
    UnsupportedExpressionError
        Naming the owner, the first unsupported construct (with a hint for Heaviside and
        DiracDelta), the subexpression and the supported vocabulary.
    """
    bad = unsupported(exprs)
    if bad:
        node, reason = min(bad, key=lambda b: sp.count_ops(b[0]))
        shown = str(node)
        shown = shown if len(shown) <= 120 else shown[:117] + "..."
        raise UnsupportedExpressionError(
            f"{owner}: {reason}, in {shown}; supported: {supported_text()} "
            "(docs/EXTENDING.md, 'What a law may use')")
