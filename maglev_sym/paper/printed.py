"""The paper's equations, transcribed exactly as printed -- errors included.

This is the only module where printed formulas live.  Nothing in the toolkit
uses them for control or code generation except the explicit
``form="printed"`` comparison option; :mod:`maglev_sym.paper.check` compares
each one with the derivation and ``docs/ERRATA.md`` explains the differences.

Each function is named after its equation number.  Symbols follow the paper:
F1, F2, F3 (flat coordinates), q1, q2, q3 (coordinates (13)), e1, e2, e3 (flat
output errors), v (correction), u (voltage), K, alpha, beta, lambda, W,
lambda1, lambda2 (gains).
"""

from __future__ import annotations

import sympy as sp

# the paper's own symbols, declared here so that this transcription depends on nothing
# of the derivation; SymPy symbols are equal by name and assumptions, so the checker
# compares these expressions with the derived ones directly
x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
u = sp.Symbol("u", real=True)
Ce, J, l, m, g, r, L, R = sp.symbols("Ce J l m g r L R", positive=True)
F1, F2, F3 = sp.symbols("F1 F2 F3", real=True)
K, alpha, beta = sp.symbols("K alpha beta", positive=True)
W, lambda1, lambda2 = sp.symbols("W lambda1 lambda2", positive=True)
q1, q2, q3 = sp.symbols("q1 q2 q3", real=True)
e1, e2, e3 = sp.symbols("e1 e2 e3", real=True)
v = sp.Symbol("v", real=True)
v_bar = sp.Symbol("v_bar", real=True)
F1_star_ddd = sp.Symbol("r3", real=True)  # F1*^(3), the same symbol as controllers.REF[3]
lam = sp.Symbol("lambda", positive=True)

# alpha1, alpha2 as printed after (2)
alpha1 = Ce / (J * l**2)
alpha2 = m * g * r / J


def sigma(s, level):
    """Saturation (15) as printed (it matches the derivation's definition)."""
    return sp.Min(sp.Max(s, -level), level)


def eq1_plant() -> sp.Matrix:
    """(1) x' = (x2, Ce/J [x3/(l sin x1)]^2 - m g r cos(x1)/J, u/L - R x3/L)."""
    return sp.Matrix([x2, Ce / J * (x3 / (l * sp.sin(x1))) ** 2 - m * g * r * sp.cos(x1) / J,
                      u / L - R * x3 / L])


def eq2_F3() -> sp.Expr:
    """(2) F3 = alpha1 (x3 / sin x1)^2 - alpha2 cos x1."""
    return alpha1 * (x3 / sp.sin(x1)) ** 2 - alpha2 * sp.cos(x1)


def eq3_x3() -> sp.Expr:
    """(3) x3 = sqrt((1/alpha1) (F3 + alpha2 cos F1) sin^2 F1)."""
    return sp.sqrt(1 / alpha1 * (F3 + alpha2 * sp.cos(F1)) * sp.sin(F1) ** 2)


def eq5_r() -> sp.Expr:
    """(5) r(F1, F2) = R/L + F2 cot F1."""
    return R / L + F2 * sp.cot(F1)


def eq4_F3dot() -> sp.Expr:
    """(4) F3' = -2 (F3 + alpha2 cos F1) r + alpha2 sin(F1) F2
    + 2 sqrt(alpha1)/L sqrt((F3 + alpha1 cos F1)/sin^2 F1) u   [alpha1 in the root: as printed]."""
    return (-2 * (F3 + alpha2 * sp.cos(F1)) * eq5_r() + alpha2 * sp.sin(F1) * F2
            + 2 * sp.sqrt(alpha1) / L * sp.sqrt((F3 + alpha1 * sp.cos(F1)) / sp.sin(F1) ** 2) * u)


def eq5_singular_set() -> sp.Expr:
    """Sentence after (5): not controllable when F1 = 0 or F3 + alpha1 cos F1 = 0."""
    return sp.Or(sp.Eq(F1, 0), sp.Eq(F3 + alpha1 * sp.cos(F1), 0))


def eq7_h() -> sp.Expr:
    """(7) h = -2 (F3 + alpha2 cos F1)(R/L + F2 cot F1) + alpha2 sin(F1) F2."""
    return (-2 * (F3 + alpha2 * sp.cos(F1)) * (R / L + F2 * sp.cot(F1))
            + alpha2 * sp.sin(F1) * F2)


def eq7_p() -> sp.Expr:
    """(7) p = 2 sqrt(alpha1)/L sqrt((F3 + alpha1 cos F1) / sin^2 F1)   [alpha1: as printed]."""
    return 2 * sp.sqrt(alpha1) / L * sp.sqrt((F3 + alpha1 * sp.cos(F1)) / sp.sin(F1) ** 2)


def eq8_u() -> sp.Expr:
    """(8) u = (-h + v_bar) / p, with h and p as printed in (7)."""
    return (-eq7_h() + v_bar) / eq7_p()


def eq13_T() -> sp.Matrix:
    """(13) q = T e with T = [[1, 2, 1], [0, 1, 1], [0, 0, 1]]."""
    return sp.Matrix([[1, 2, 1], [0, 1, 1], [0, 0, 1]])


def eq14_qdot() -> sp.Matrix:
    """(14) q1' = q2 + q3 + v, q2' = q3 + v, q3' = v."""
    return sp.Matrix([q2 + q3 + v, q3 + v, v])


def _outer() -> sp.Expr:
    return K * sigma((q2 + sigma(q1, beta)) / K, alpha)


def eq16_v() -> sp.Expr:
    """(16) v = -q3 - K sigma_alpha((q2 + sigma_beta(q1)) / K)."""
    return -q3 - _outer()


def eq18_V3dot() -> sp.Expr:
    """(18) V3' = -q3^2 - q3 K sigma_alpha((q2 + sigma_beta(q1)) / K)."""
    return -q3**2 - q3 * _outer()


def eq19_claim() -> tuple[sp.Expr, sp.Expr]:
    """(19) text: "V3 < 0 when |q3| >= alpha K"; returns (region, quantity claimed < 0)."""
    return sp.Abs(q3) >= alpha * K, eq18_V3dot()


def eq20_V2dot() -> sp.Expr:
    """(20) V2' = -q2 K sigma_alpha((q2 + sigma_beta(q1)) / K)."""
    return -q2 * _outer()


def eq21_claim() -> tuple[sp.Expr, sp.Expr]:
    """(20)-(21) text: "if |q2| > beta then V2' < 0" (with alpha > 2 beta)."""
    return sp.Abs(q2) > beta, eq20_V2dot()


def eq22_v() -> sp.Expr:
    """(22) v = -q3 - q2 - sigma_beta(q1), claimed once |q2| < beta."""
    return -q3 - q2 - sigma(q1, beta)


def eq23_q1dot() -> sp.Expr:
    """(23) q1' = -sigma_beta(q1)."""
    return -sigma(q1, beta)


def eq24_V1dot() -> sp.Expr:
    """(24) V1' = -q1 sigma_beta(q1)."""
    return -q1 * sigma(q1, beta)


def eq25_claim() -> sp.Expr:
    """(25) |q1(t)| < 0 for all t > T3."""
    return sp.Abs(q1) < 0


def eq26_conditions() -> sp.Expr:
    """(26) alpha > 2 beta, beta > 0."""
    return sp.And(alpha > 2 * beta, beta > 0)


def eq27_rule() -> dict:
    """(27) alpha = 2 lambda, beta = lambda, lambda > 0."""
    return {alpha: 2 * lam, beta: lam}


def eq28_v() -> sp.Expr:
    """(28) v = -q3 - q2 - q1 after T3."""
    return -q3 - q2 - q1


def eq29_closed_loop() -> sp.Matrix:
    """(29) q1' = -q1, q2' = -q2 - q3, q3' = -q3 - q2 - q1."""
    return sp.Matrix([-q1, -q2 - q3, -q3 - q2 - q1])


def eq32_M() -> sp.Matrix:
    """(32) M = [[1, 1/2, 1/2], [1/2, 1, 1/2], [1/2, 1/2, 1]]."""
    h = sp.Rational(1, 2)
    return sp.Matrix([[1, h, h], [h, 1, h], [h, h, 1]])


def eq31_Vdot() -> sp.Expr:
    """(31) "V(q, t) = -q^T M q" (printed without the dot on V): the right-hand side."""
    q = sp.Matrix([q1, q2, q3])
    return -(q.T * eq32_M() * q)[0, 0]


def eq32_lambda_min() -> sp.Expr:
    """Text after (32): lambda_min{M} = 1/2."""
    return sp.Rational(1, 2)


def eq33_sliding() -> dict[str, sp.Expr]:
    """(33) v_sm = F1*''' - lambda2 e3 - lambda1 e2 - W sign(sigma),
    sigma = e3 + lambda2 e2 + lambda1 e1."""
    s = e3 + lambda2 * e2 + lambda1 * e1
    return {"v_sm": F1_star_ddd - lambda2 * e3 - lambda1 * e2 - W * sp.sign(s), "sigma": s}


#: Section 4 values as printed ("Ce = 9.9081 x ^-6" read as 9.9081e-6)
SECTION4 = {
    "Ce": 9.9081e-6, "J": 0.01, "l": 0.2, "m": 0.6, "g": 9.81, "r": 0.009, "L": 0.2703,
    "R": 4.5, "alpha": 3.0, "beta": 1.5, "K": 1.0, "W": 20.0, "lambda2": 24.0, "lambda1": 36.0,
    "x0_rest_to_rest": (-0.1, 0.0, 0.5),
}


def printed_h_p_state(F) -> tuple[sp.Expr, sp.Expr]:
    """The printed h and p of (7), written in the state through flat coordinates ``F(x)``.

    For the ``form="printed"`` comparison option only (see docs/ERRATA.md).
    """
    sub = {F1: F[0], F2: F[1], F3: F[2]}
    return eq7_h().subs(sub, simultaneous=True), eq7_p().subs(sub, simultaneous=True)
