"""Compare every printed equation of the paper with the derivation.

Each :class:`Check` pairs a printed object from :mod:`maglev_sym.paper.printed` with the
corresponding derived object and a sampler of admissible points.  The checker

1. tries symbolic simplification of ``printed - derived`` to zero, and
2. evaluates both at random admissible points (seeded, so the report is
   reproducible), reporting the largest residual and a counterexample.

Kinds of checks: ``expr`` (expressions or matrices), ``claim`` (the paper says
"quantity < 0 on region"), ``predicate`` (two logical conditions),
``zero_set`` (two descriptions of a set as the zeros of expressions) and
``definition`` (adopted as printed; a sanity property is checked).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .. import controllers
from ..controllers.nested import GAINS
from ..spec.vectors import REL_TOL as RULE_TOL  # the tolerance symbol of declared rules
from . import names
from . import names as flatness
from . import printed as paper
from .names import PLANT_SYMBOLS, alpha1, alpha2, u, vector_field, x1, x2, x3

__all__ = ["Check", "CheckResult", "default_checks", "run_checks", "report_markdown",
           "check_expression"]

N_SAMPLES = 400
REL_TOL = 1e-9
SEED = 20261213

q1, q2, q3 = paper.q1, paper.q2, paper.q3
e1, e2, e3 = paper.e1, paper.e2, paper.e3
K, alpha, beta, omega = names.NESTED_GAIN_SYMBOLS
W, lam1, lam2 = names.SLIDING_GAIN_SYMBOLS
F1, F2, F3 = flatness.F1s, flatness.F2s, flatness.F3s
Q = sp.Matrix([q1, q2, q3])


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


# ----------------------------------------------------------------------------- samplers
def _corrected_26():
    """The corrected gain rule alpha K >= 2 beta, as declared on the nested gains (no tolerance)."""
    (rule,) = [c.relation.subs(RULE_TOL, 0) for c in GAINS.constraints
               if len(c.relation.free_symbols - {RULE_TOL}) > 1]  # the one non-positivity rule
    # the declaration keeps real twins of the symbols; express it in the derivation's
    return rule.xreplace({sp.Symbol(s.name, real=True): s for s in GAINS.symbols})


def _plant(rng, n):
    nominal = {s: paper.SECTION4[s.name] for s in PLANT_SYMBOLS}
    return {s: v * rng.uniform(0.5, 2.0, n) for s, v in nominal.items()}


def _num(expr, pts):
    syms = sorted(expr.free_symbols, key=str) if hasattr(expr, "free_symbols") else []
    f = sp.lambdify(syms, expr, modules="numpy")
    n = len(next(iter(pts.values())))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.broadcast_to(np.asarray(f(*[pts[s] for s in syms]), dtype=float), (n,))


def sample_admissible(rng: np.random.Generator, n: int) -> dict:
    """Admissible points of plant and flat coordinates (x3 >= 0 branch, both signs of sin x1)."""
    pts = _plant(rng, n)
    sgn = rng.choice([-1.0, 1.0], n)
    pts[F1] = sgn * rng.uniform(0.05, 1.4, n)
    pts[F2] = rng.uniform(-2.0, 2.0, n)
    Wm = rng.uniform(0.05, 50.0, n)
    pts[F3] = Wm - _num(alpha2, pts) * np.cos(pts[F1])
    pts[x1], pts[x2] = pts[F1], pts[F2]
    pts[x3] = np.abs(np.sin(pts[F1])) * np.sqrt(Wm / _num(alpha1, pts))
    pts[u] = rng.uniform(-20, 20, n)
    pts[paper.v_bar] = rng.uniform(-20, 20, n)
    return pts


def sample_chain(rng: np.random.Generator, n: int, corrected: bool = True) -> dict:
    """Points of the error chain: q, v, e and gains (alpha K >= 2 beta if ``corrected``)."""
    pts = {s: rng.uniform(-5, 5, n) for s in (q1, q2, q3, e1, e2, e3, paper.v, paper.F1_star_ddd)}
    pts[K] = rng.uniform(0.2, 5.0, n)
    pts[beta] = rng.uniform(0.1, 3.0, n)
    lo = 2 * pts[beta] / pts[K] if corrected else 2 * pts[beta]
    pts[alpha] = lo * rng.uniform(1.0, 3.0, n)
    pts[W], pts[lam1], pts[lam2] = (rng.uniform(0.1, 50, n) for _ in range(3))
    pts[paper.lam] = rng.uniform(0.1, 5, n)
    return pts


def _regime(pts, inner: bool):
    """Restrict chain samples to |q2| < beta (and |q1| <= beta if ``inner``)."""
    pts[q2] = pts[beta] * np.random.default_rng(1).uniform(-0.999, 0.999, len(pts[q2]))
    if inner:
        pts[q1] = pts[beta] * np.random.default_rng(2).uniform(-1, 1, len(pts[q1]))
    return pts


def _sample_eq19(rng, n):
    pts = sample_chain(rng, n)
    # half the points exactly on the boundary |q3| = alpha K, with the outer term saturated
    # at the opposite sign: there V3' = 0, so "V3' < 0 for |q3| >= alpha K" fails.
    half = n // 2
    s = rng.choice([-1.0, 1.0], n)
    pts[q3][:half] = (s * pts[alpha] * pts[K])[:half]
    pts[q2][:half] = (-s * 10 * pts[alpha] * pts[K])[:half]
    pts[q3][half:] = (s * pts[alpha] * pts[K] * rng.uniform(1.0001, 3, n))[half:]
    return pts


def _sample_eq21(rng, n):
    pts = sample_chain(rng, n)
    s = rng.choice([-1.0, 1.0], n)
    pts[q2] = s * pts[beta] * rng.uniform(1.0001, 4, n)
    return pts


# ----------------------------------------------------------------------------- derived objects
def _sat(s, m, active=True):
    return controllers.sat(s, m) if active else s


def derived_v(q=Q, outer=True, inner=True):
    """v of (16) (omega = 1) with either saturation optionally replaced by the identity."""
    return -q[2] - K * _sat((q[1] + _sat(q[0], beta, inner)) / K, alpha, outer)


def derived_chain(v):
    """q' for the error chain e''' = v written in q = T e: q' = T (e2, e3, v), e = T^-1 q."""
    e = names.T_MATRIX.inv() * Q
    return names.T_MATRIX * sp.Matrix([e[1], e[2], v])


def _flat_subs(expr):
    """Express a state-form expression in flat coordinates (x3 >= 0 branch)."""
    inv = flatness.flat_inverse(1)
    return expr.subs(x3, inv[2]).subs({x1: F1, x2: F2})


def derived_r():
    """r of (5), derived: solve (4) in the form -2 W r + alpha2 sin(F1) F2 for r."""
    Wm = flatness.magnetic_term()
    return sp.simplify(-(flatness.h_flat() - alpha2 * sp.sin(F1) * F2) / (2 * Wm))


def derived_M():
    """M with V' = -q^T M q along the corrected unsaturated closed loop."""
    Vdot = (Q.T * derived_chain(derived_v(outer=False, inner=False)))[0, 0]
    return -sp.hessian(Vdot, Q) / 2


def _derived_sliding():
    r = controllers.REF
    e = sp.Matrix([e1, e2, e3])
    sigma = e[2] + lam2 * e[1] + lam1 * e[0]
    # derived from the requirement sigma' = -W sign(sigma) with e3' = v_sm - x1*'''
    vsm = sp.Symbol("vsm")
    sol = sp.solve(sp.Eq(vsm - r[3] + lam2 * e[2] + lam1 * e[1], -W * sp.sign(sigma)), vsm)[0]
    return {"v_sm": sol, "sigma": sigma}


# ----------------------------------------------------------------------------- checks
def default_checks() -> list[Check]:
    """All checks of the printed equations, in equation order."""
    adm = sample_admissible
    return [
        Check("(1)", "plant vector field", "expr", paper.eq1_plant, vector_field, adm,
              "The model is the one definition taken from the paper."),
        Check("(2)", "flat coordinate F3", "expr", paper.eq2_F3, lambda: flatness.flat_map()[2],
              adm, "F3 = L_f^2 x1, derived by differentiating x1 twice along (1)."),
        Check("(3)", "inverse: current x3(F)", "expr", paper.eq3_x3,
              lambda: flatness.flat_inverse(1)[2], adm,
              "Printed (3) is the x3 >= 0 branch; x3 <= 0 is the other solution."),
        Check("(4)", "flat dynamics F3'", "expr", paper.eq4_F3dot,
              lambda: flatness.h_flat() + flatness.p_flat(1) * u, adm,
              "Derived: F3' = L_f F3 along (1) with x3 >= 0."),
        Check("(5)", "r(F1, F2)", "expr", paper.eq5_r, derived_r, adm),
        Check("(5) text", "singular set", "zero_set",
              lambda: [F1, F3 + paper.alpha1 * sp.cos(F1)],
              lambda: [sp.sin(F1), flatness.magnetic_term()], _sample_singular,
              "Derived: sin F1 = 0 (zero air gap) or F3 + alpha2 cos F1 = 0 (zero current)."),
        Check("(7) h", "drift term h(F)", "expr", paper.eq7_h, flatness.h_flat, adm),
        Check("(7) p", "input gain p(F)", "expr", paper.eq7_p, lambda: flatness.p_flat(1), adm,
              "Derived: p = 2 alpha1 x3/(L sin^2 x1); in F with x3 >= 0."),
        Check("(8)", "linearizing input", "expr", paper.eq8_u,
              lambda: _flat_subs(_linearizing_u()), adm,
              "Derived: solve h + p u = v_bar for u (state form h(x), p(x))."),
        Check("(13)", "coordinates q = T e", "definition", paper.eq13_T,
              lambda: names.T_MATRIX, lambda rng, n: {},
              "Adopted as printed; det T = 1 so it is invertible."),
        Check("(14)", "chain in q", "expr", paper.eq14_qdot,
              lambda: derived_chain(paper.v), sample_chain),
        Check("(16)", "nested saturation v", "expr", paper.eq16_v,
              lambda: derived_v().subs(omega, 1), sample_chain),
        Check("(18)", "V3'", "expr", paper.eq18_V3dot,
              lambda: q3 * derived_chain(derived_v())[2], sample_chain),
        Check("(19)", "V3' < 0 for |q3| >= alpha K", "claim", paper.eq19_claim,
              lambda: (sp.Abs(q3) > alpha * K, q3 * derived_chain(derived_v())[2]),
              _sample_eq19,
              "Derived: V3' <= -|q3| (|q3| - alpha K), negative only for |q3| > alpha K."),
        Check("(20)", "V2'", "expr", paper.eq20_V2dot,
              lambda: q2 * derived_chain(derived_v())[1], sample_chain),
        Check("(21)", "V2' < 0 for |q2| > beta", "claim", paper.eq21_claim,
              lambda: (sp.Abs(q2) > beta, q2 * derived_chain(derived_v())[1]), _sample_eq21),
        Check("(22)", "v once |q2| < beta", "expr", paper.eq22_v, derived_v,
              lambda rng, n: _regime(sample_chain(rng, n), inner=False),
              "Sampled with |q2| < beta and the corrected condition alpha K >= 2 beta."),
        Check("(23)", "q1' once |q2| < beta", "expr", paper.eq23_q1dot,
              lambda: derived_chain(derived_v())[0],
              lambda rng, n: _regime(sample_chain(rng, n), inner=False)),
        Check("(24)", "V1'", "expr", paper.eq24_V1dot,
              lambda: q1 * derived_chain(derived_v())[0],
              lambda rng, n: _regime(sample_chain(rng, n), inner=False)),
        Check("(25)", "bound on q1 after T3", "predicate", paper.eq25_claim,
              lambda: sp.Abs(q1) <= beta, sample_chain,
              "Derived: q1' = -sigma_beta(q1) reaches |q1| <= beta in finite time, then "
              "decays exponentially; |q1| < 0 is impossible."),
        Check("(26)", "gain conditions", "predicate", paper.eq26_conditions,
              lambda: sp.And(_corrected_26(), beta > 0),
              lambda rng, n: sample_chain(rng, n, corrected=False),
              "Derived: |q2| <= beta, |q1| <= beta must imply |q2 + sigma_beta(q1)| <= alpha K."),
        Check("(27)", "gain rule satisfies (26)", "predicate",
              lambda: paper.eq26_conditions().subs(paper.eq27_rule()).subs(K, 1),
              lambda: sp.And(_corrected_26(), beta > 0).subs(paper.eq27_rule()).subs(K, 1),
              sample_chain,
              "Printed (27) substituted into printed (26) gives 2 lambda > 2 lambda: false."),
        Check("(28)", "v after T3", "expr", paper.eq28_v, derived_v,
              lambda rng, n: _regime(sample_chain(rng, n), inner=True)),
        Check("(29)", "unsaturated closed loop", "expr", paper.eq29_closed_loop,
              lambda: derived_chain(derived_v(outer=False, inner=False)), sample_chain),
        Check("(31)", "V' = -q^T M q", "expr", paper.eq31_Vdot,
              lambda: (Q.T * derived_chain(derived_v(outer=False, inner=False)))[0, 0],
              sample_chain, "Printed with V instead of V' on the left-hand side."),
        Check("(32)", "matrix M", "expr", paper.eq32_M, derived_M, lambda rng, n: {}),
        Check("(32) text", "lambda_min(M)", "expr", paper.eq32_lambda_min,
              lambda: min(derived_M().eigenvals()), lambda rng, n: {}),
        Check("(33) v_sm", "sliding-mode input", "expr", lambda: paper.eq33_sliding()["v_sm"],
              lambda: _derived_sliding()["v_sm"], sample_chain,
              "Derived from sigma' = -W sign(sigma) with e3' = v_sm - x1*'''."),
        Check("(33) sigma", "sliding surface", "expr", lambda: paper.eq33_sliding()["sigma"],
              lambda: _derived_sliding()["sigma"], sample_chain),
    ]


def _linearizing_u():
    return (paper.v_bar - flatness.h_state()) / flatness.p_state()


def _sample_singular(rng, n):
    """Points on each component of the printed and of the derived singular set."""
    pts = _plant(rng, n)
    pts[F2] = rng.uniform(-2, 2, n)
    comp = rng.integers(0, 4, n)
    f1 = rng.uniform(0.05, 1.4, n) * rng.choice([-1.0, 1.0], n)
    f1 = np.where(comp == 0, 0.0, np.where(comp == 1, np.pi, f1))
    a1, a2 = _num(alpha1, pts), _num(alpha2, pts)
    f3 = np.where(comp == 2, -a2 * np.cos(f1), np.where(comp == 3, -a1 * np.cos(f1),
                                                        rng.uniform(-5, 5, n)))
    pts[F1], pts[F3] = f1, f3
    return pts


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
            pv, dv = _num(sp.sympify(p), pts), _num(sp.sympify(d), pts)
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
    in_p = _num(p_region, pts).astype(bool)
    qty = _num(p_qty, pts)
    bad = in_p & ~(qty < 0)
    in_d = _num(d_region, pts).astype(bool)
    d_bad = in_d & ~(_num(d_qty, pts) < 0)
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
    pv = np.broadcast_to(_num(p, pts).astype(bool), (n,)) if p not in (sp.true, sp.false) else \
        np.full(n, bool(p))
    dv = np.broadcast_to(_num(d, pts).astype(bool), (n,)) if d not in (sp.true, sp.false) else \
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
        vals = [np.abs(_num(e, pts)) for e in exprs]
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


def run_checks(checks: list[Check] | None = None) -> list[CheckResult]:
    """Run all checks (``default_checks()`` if none given)."""
    return [run_check(c) for c in (default_checks() if checks is None else checks)]


def _fmt_cx(cx: dict, limit: int = 6) -> str:
    keys = [k for k in cx if k in _INTERESTING] or list(cx)
    return ", ".join(f"{k}={cx[k]:.4g}" for k in keys[:limit])


_INTERESTING = {"F1", "F2", "F3", "x1", "x3", "q1", "q2", "q3", "K", "alpha", "beta", "lambda",
                "Ce", "u"}


def report_markdown(results: list[CheckResult]) -> str:
    """The report as a Markdown table (deterministic: no timestamps)."""
    lines = [
        "# Printed equations vs derivation",
        "",
        "Generated by `python -m maglev_sym check-paper` (do not edit; a test fails if stale).",
        f"Numeric evaluation at {N_SAMPLES} seeded random admissible points per equation, "
        f"relative tolerance {REL_TOL:g}. See `docs/ERRATA.md` for the explanation of each "
        "discrepancy.",
        "",
        "| eq. | what | verdict | symbolic | max residual | residual / counterexample |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        detail = r.residual
        if r.counterexample:
            detail += f" at {_fmt_cx(r.counterexample)}"
        detail = detail.replace("|", "\\|").replace("\n", " ")
        mr = "-" if r.kind in ("predicate", "zero_set", "definition") else (
            "0" if r.max_residual == 0 else f"{r.max_residual:.2e}")
        lines.append(f"| {r.eq} | {r.title} | **{r.verdict}** | {r.symbolic} | {mr} | {detail} |")
    n_bad = sum(not r.ok for r in results)
    lines += ["", f"{len(results)} checks, {n_bad} discrepancies.", ""]
    return "\n".join(lines)


def report_table(results: list[CheckResult]) -> str:
    """Plain-text table for the terminal."""
    w = max(len(r.eq) for r in results)
    out = [f"{'eq.':<{w}}  {'verdict':<12} {'symbolic':<12} what"]
    for r in results:
        out.append(f"{r.eq:<{w}}  {r.verdict:<12} {r.symbolic:<12} {r.title}")
    out.append(f"{sum(not r.ok for r in results)} of {len(results)} printed equations differ "
               "from the derivation (details: docs/paper-check.md)")
    return "\n".join(out)




