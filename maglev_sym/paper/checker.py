"""The checker of printed equations: a :class:`Check` compared with the derivation.

:func:`run_check` evaluates one :class:`Check` (a printed object, the derived one and a
sampler of admissible points) into a :class:`CheckResult`:

1. symbolic simplification of ``printed - derived`` to zero, and
2. evaluation of both at random admissible points (seeded, so the report is
   reproducible), reporting the largest residual and a counterexample.

Kinds of checks: ``expr`` (expressions or matrices: :func:`check_expression`), ``claim``
(the paper says "quantity < 0 on region"), ``predicate`` (two logical conditions),
``zero_set`` (two descriptions of a set as the zeros of expressions) and ``definition``
(adopted as printed; a sanity property is checked).  The checks of the paper are
:mod:`maglev_sym.paper.check`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .names import F3s as F3

__all__ = ["Check", "CheckResult", "check_expression", "run_check", "numeric", "N_SAMPLES",
           "REL_TOL", "SEED"]

N_SAMPLES = 400
REL_TOL = 1e-9
SEED = 20261213


@dataclass
class Check:
    """One printed equation and what the derivation says it should be."""

    eq: str
    title: str
    kind: str
    printed: Callable[[], object]
    derived: Callable[[], object]
    sampler: Callable[[np.random.Generator, int], dict]
    note: str = ""


@dataclass
class CheckResult:
    """Outcome of one :class:`Check`."""

    eq: str
    title: str
    kind: str
    verdict: str  # "equal", "differs", "claim holds", "claim fails", "definition"
    symbolic: str  # "zero", "nonzero", "inconclusive", "n/a"
    max_residual: float
    counterexample: dict = field(default_factory=dict)
    residual: str = ""
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.verdict in ("equal", "claim holds", "definition")


def numeric(expr, pts: dict) -> np.ndarray:
    """``expr`` evaluated with NumPy at every sampled point.

    Parameters
    ----------
    expr : sympy.Expr or number
    pts : dict
        Symbol -> array of its values at the points (every array of the same length n);
        it must give every free symbol of ``expr``.

    Returns
    -------
    numpy.ndarray
        The n values as floats (a constant is broadcast; NaN where ``expr`` is undefined).
    """
    syms = sorted(expr.free_symbols, key=str) if hasattr(expr, "free_symbols") else []
    f = sp.lambdify(syms, expr, modules="numpy")
    n = len(next(iter(pts.values())))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.broadcast_to(np.asarray(f(*[pts[s] for s in syms]), dtype=float), (n,))


# ----------------------------------------------------------------------------- evaluation
def _as_list(obj):
    if isinstance(obj, sp.MatrixBase):
        return list(obj)
    if isinstance(obj, (list, tuple)):
        return list(obj)
    return [obj]


def _symbolic_zero(diff) -> str:
    try:
        s = sp.simplify(diff)
    except Exception:  # pragma: no cover - simplification failure is only "inconclusive"
        return "inconclusive"
    if s == 0:
        return "zero"
    if s.is_number:
        return "nonzero"
    return "inconclusive"


def _counterexample(pts, i):
    return {str(s): float(np.asarray(v)[i]) for s, v in sorted(pts.items(), key=lambda kv: str(kv[0]))
            if np.ndim(v) and len(v) > i}


def check_expression(printed, derived, pts: dict, eq: str = "", title: str = "",
                     note: str = "") -> CheckResult:
    """Compare two expressions (or equal-shaped matrices) symbolically and at ``pts``."""
    P, D = _as_list(printed), _as_list(derived)
    if len(P) != len(D):
        raise ValueError(f"{eq}: printed has {len(P)} components, derived {len(D)}")
    diffs = [sp.sympify(p) - sp.sympify(d) for p, d in zip(P, D)]
    sym = [_symbolic_zero(d) for d in diffs]
    symbolic = "zero" if all(s == "zero" for s in sym) else (
        "nonzero" if "nonzero" in sym else "inconclusive")
    worst, where, comp, undefined = 0.0, None, None, 0
    if pts:
        for k, (p, d) in enumerate(zip(P, D)):
            pv, dv = numeric(sp.sympify(p), pts), numeric(sp.sympify(d), pts)
            with np.errstate(invalid="ignore"):
                res = np.abs(pv - dv) / np.maximum(1.0, np.abs(dv))
            undefined += int(np.sum(~np.isfinite(pv) & np.isfinite(dv)))
            res = np.where(np.isfinite(res), res, 0.0)
            i = int(np.argmax(res))
            if res[i] > worst:
                worst, where, comp = float(res[i]), i, k
    else:  # constant objects: exact comparison
        worst = max(abs(float(sp.N(d))) for d in diffs)
    numeric_equal = worst <= REL_TOL and undefined == 0
    verdict = "equal" if (numeric_equal and symbolic != "nonzero") else "differs"
    cx = _counterexample(pts, where) if (not numeric_equal and where is not None) else {}
    residual = ""
    if verdict == "differs":
        bad = diffs[comp if comp is not None else 0]
        residual = str(sp.simplify(bad))
        if len(residual) > 160:
            residual = residual[:157] + "..."
        if comp is not None and len(P) > 1:
            residual = f"component {comp + 1}: {residual}"
        if undefined:
            residual += f"; printed form undefined (NaN) at {undefined} points where derived is finite"
    return CheckResult(eq, title, "expr", verdict, symbolic, worst, cx, residual, note)


def _run_claim(c: Check, pts) -> CheckResult:
    (p_region, p_qty), (d_region, d_qty) = c.printed(), c.derived()
    in_p = numeric(p_region, pts).astype(bool)
    qty = numeric(p_qty, pts)
    bad = in_p & ~(qty < 0)
    in_d = numeric(d_region, pts).astype(bool)
    d_bad = in_d & ~(numeric(d_qty, pts) < 0)
    holds_derived = not d_bad.any()
    if bad.any():
        i = int(np.argmax(bad))
        return CheckResult(c.eq, c.title, "claim", "claim fails", "n/a", float(qty[i]),
                           _counterexample(pts, i),
                           f"quantity = {qty[i]:.6g} >= 0 in the printed region; corrected claim "
                           f"{'holds' if holds_derived else 'FAILS'} at all samples", c.note)
    return CheckResult(c.eq, c.title, "claim",
                       "claim holds" if holds_derived else "claim fails", "n/a",
                       float(np.max(np.where(in_p, qty, -np.inf), initial=-np.inf)), {}, "", c.note)


def _run_predicate(c: Check, pts) -> CheckResult:
    p, d = sp.sympify(c.printed()), sp.sympify(c.derived())
    n = len(next(iter(pts.values())))
    pv = np.broadcast_to(numeric(p, pts).astype(bool), (n,)) if p not in (sp.true, sp.false) else \
        np.full(n, bool(p))
    dv = np.broadcast_to(numeric(d, pts).astype(bool), (n,)) if d not in (sp.true, sp.false) else \
        np.full(n, bool(d))
    differ = pv != dv
    if differ.any():
        i = int(np.argmax(differ))
        return CheckResult(c.eq, c.title, "predicate", "differs", "n/a", float(differ.mean()),
                           _counterexample(pts, i),
                           f"printed is {bool(pv[i])}, derived is {bool(dv[i])} "
                           f"({100 * differ.mean():.0f}% of samples disagree)", c.note)
    return CheckResult(c.eq, c.title, "predicate", "equal", "n/a", 0.0, {}, "", c.note)


def _run_zero_set(c: Check, pts) -> CheckResult:
    P, D = c.printed(), c.derived()

    def on_set(exprs):
        vals = [np.abs(numeric(e, pts)) for e in exprs]
        return np.logical_or.reduce([v < 1e-9 * (1 + np.abs(pts[F3])) for v in vals])

    pv, dv = on_set(P), on_set(D)
    differ = pv != dv
    if differ.any():
        i = int(np.argmax(differ))
        return CheckResult(c.eq, c.title, "zero_set", "differs", "n/a", float(differ.mean()),
                           _counterexample(pts, i),
                           f"point is {'in' if pv[i] else 'not in'} the printed set and "
                           f"{'in' if dv[i] else 'not in'} the derived set", c.note)
    return CheckResult(c.eq, c.title, "zero_set", "equal", "n/a", 0.0, {}, "", c.note)


def run_check(c: Check, n: int = N_SAMPLES, seed: int = SEED) -> CheckResult:
    """Run one check with its own seeded sampler."""
    rng = np.random.default_rng(seed)
    pts = c.sampler(rng, n)
    if c.kind == "expr":
        res = check_expression(c.printed(), c.derived(), pts, c.eq, c.title, c.note)
        res.kind = "expr"
        return res
    if c.kind == "claim":
        return _run_claim(c, pts)
    if c.kind == "predicate":
        return _run_predicate(c, pts)
    if c.kind == "zero_set":
        return _run_zero_set(c, pts)
    if c.kind == "definition":
        T = sp.Matrix(c.printed())
        same = T == sp.Matrix(c.derived())
        return CheckResult(c.eq, c.title, "definition", "definition" if same else "differs",
                           "zero" if same else "nonzero", 0.0, {},
                           f"det = {T.det()}", c.note)
    raise ValueError(f"unknown check kind {c.kind!r}")
