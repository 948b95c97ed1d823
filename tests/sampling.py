"""Random admissible inputs for the generated functions, and independent plant formulas.

The formulas here (alpha1, alpha2, F3, the inverse of the coordinates (13)) are
written out by hand from the paper's definitions, not imported from the package,
so that the points the tests construct do not depend on the code under test.
"""

from __future__ import annotations

import numpy as np

from maglev_sym.paper.printed import SECTION4  # the paper's values, transcribed as printed

#: the paper's plant names in the order of its Section 4 (and of the C vector)
PAPER_PLANT_NAMES = ("Ce", "J", "l", "m", "g", "r", "L", "R")
PAPER_PLANT = np.array([SECTION4[n] for n in PAPER_PLANT_NAMES])
#: the inverse of T of (13): e = T^-1 q
T_INV = np.array([[1.0, -2.0, 1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]])


def plants(rng: np.random.Generator, n: int, lo: float = 0.5, hi: float = 2.0) -> np.ndarray:
    """(n, 8) plant vectors: every paper value times an independent factor in [lo, hi]."""
    return PAPER_PLANT * rng.uniform(lo, hi, (n, 8))


def alpha1(plant):
    Ce, J, l = plant[..., 0], plant[..., 1], plant[..., 2]
    return Ce / (J * l**2)


def alpha2(plant):
    J, m, g, r = plant[..., 1], plant[..., 3], plant[..., 4], plant[..., 5]
    return m * g * r / J


def flat_F(x, plant):
    """(n, 3) flat coordinates F = (x1, x2, alpha1 x3^2 / sin^2 x1 - alpha2 cos x1), eq. (2)."""
    x1, x2, x3 = x[..., 0], x[..., 1], x[..., 2]
    F3 = alpha1(plant) * x3**2 / np.sin(x1) ** 2 - alpha2(plant) * np.cos(x1)
    return np.stack([x1, x2, F3], axis=-1)


def nested_gains(rng, n, omega=(0.5, 5.0)) -> np.ndarray:
    """(n, 4) gains (K, alpha, beta, omega) with alpha K >= 2 beta (a tenth exactly equal)."""
    K = rng.uniform(0.2, 5.0, n)
    beta = rng.uniform(0.1, 3.0, n)
    f = rng.uniform(1.0, 3.0, n)
    f[: n // 10] = 1.0  # the boundary alpha K = 2 beta, like the paper's (3, 1.5, 1)
    alpha = 2.0 * beta / K * f
    return np.stack([K, alpha, beta, rng.uniform(*omega, n)], axis=1)


def sliding_gains(rng, n) -> np.ndarray:
    """(n, 3) gains (W, lambda1, lambda2), each in [0.5, 60]."""
    return rng.uniform(0.5, 60.0, (n, 3))


def signed(rng, n, lo, hi):
    """Uniform magnitudes in [lo, hi] with random signs."""
    return rng.choice([-1.0, 1.0], n) * rng.uniform(lo, hi, n)


def states(rng, n, x1=(0.05, 1.4), x2=(-3.0, 3.0), x3=(0.05, 10.0)) -> np.ndarray:
    """(n, 3) states: |x1| in x1, x2 in x2, |x3| in x3 (both signs of x1 and x3)."""
    return np.stack([signed(rng, n, *x1), rng.uniform(*x2, n), signed(rng, n, *x3)], axis=1)


def e_from_q(q, omega):
    """e with q = T diag(1, 1/omega, 1/omega^2) e (the scaled coordinates (13))."""
    et = q @ T_INV.T
    return et * np.stack([np.ones_like(omega), omega, omega**2], axis=-1)


def reference_for_errors(x, plant, e, r3):
    """(n, 4) reference (r0, r1, r2, r3) such that F(x) - (r0, r1, r2) = e."""
    return np.column_stack([flat_F(x, plant) - e, r3])


def corner_q(rng, n, gains):
    """q near the corners of (16): |q1| ~ beta and |q2 + sat(q1)| ~ alpha K (both sides)."""
    K, alpha, beta = gains[:, 0], gains[:, 1], gains[:, 2]
    d1 = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-9, -2, n)
    d2 = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-9, -2, n)
    q1 = rng.choice([-1.0, 1.0], n) * beta * (1 + d1)
    sat_q1 = np.clip(q1, -beta, beta)
    q2 = rng.choice([-1.0, 1.0], n) * alpha * K * (1 + d2) - sat_q1
    q3 = rng.uniform(-5, 5, n)
    return np.stack([q1, q2, q3], axis=1)
