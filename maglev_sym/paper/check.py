"""The checks of every printed equation of the paper against the derivation.

Each :class:`~maglev_sym.paper.checker.Check` of :func:`default_checks` pairs a printed
object from :mod:`maglev_sym.paper.printed` with the corresponding derived object and a
sampler of admissible points; :func:`run_checks` runs them with
:mod:`maglev_sym.paper.checker` (the report: :mod:`maglev_sym.paper.check_report`).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .. import controllers
from ..controllers.nested import GAINS
from ..spec.vectors import REL_TOL as RULE_TOL  # the tolerance symbol of declared rules
from . import names
from . import names as flatness
from . import printed as paper
from .checker import Check, CheckResult, numeric, run_check
from .names import PLANT_SYMBOLS, alpha1, alpha2, u, vector_field, x1, x2, x3

__all__ = ["default_checks", "run_checks", "sample_admissible", "sample_chain", "derived_v",
           "derived_chain", "derived_r", "derived_M"]

q1, q2, q3 = paper.q1, paper.q2, paper.q3
e1, e2, e3 = paper.e1, paper.e2, paper.e3
K, alpha, beta, omega = names.NESTED_GAIN_SYMBOLS
W, lam1, lam2 = names.SLIDING_GAIN_SYMBOLS
F1, F2, F3 = flatness.F1s, flatness.F2s, flatness.F3s
Q = sp.Matrix([q1, q2, q3])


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


def sample_admissible(rng: np.random.Generator, n: int) -> dict:
    """Admissible points of plant and flat coordinates (x3 >= 0 branch, both signs of sin x1)."""
    pts = _plant(rng, n)
    sgn = rng.choice([-1.0, 1.0], n)
    pts[F1] = sgn * rng.uniform(0.05, 1.4, n)
    pts[F2] = rng.uniform(-2.0, 2.0, n)
    Wm = rng.uniform(0.05, 50.0, n)
    pts[F3] = Wm - numeric(alpha2, pts) * np.cos(pts[F1])
    pts[x1], pts[x2] = pts[F1], pts[F2]
    pts[x3] = np.abs(np.sin(pts[F1])) * np.sqrt(Wm / numeric(alpha1, pts))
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
    a1, a2 = numeric(alpha1, pts), numeric(alpha2, pts)
    f3 = np.where(comp == 2, -a2 * np.cos(f1), np.where(comp == 3, -a1 * np.cos(f1),
                                                        rng.uniform(-5, 5, n)))
    pts[F1], pts[F3] = f1, f3
    return pts


def run_checks(checks: list[Check] | None = None) -> list[CheckResult]:
    """Run all checks (``default_checks()`` if none given)."""
    return [run_check(c) for c in (default_checks() if checks is None else checks)]
