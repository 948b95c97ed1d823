"""The beam balance, by hand from the paper's (1) and (2) (tests/sampling.py)."""

import numpy as np
from sampling import alpha1, alpha2, flat_F
from tolerances import P_MIN, SIN_MIN

GAP_MIN = SIN_MIN
#: (field, value) of a plant vector whose derived constant leaves the normal range:
#: alpha2 = m g r / J overflows (m = 1e308), alpha1 = Ce / (J l^2) underflows (l = 1e-200,
#: J = 1e305: subnormal)
INVALID_PLANTS = ((3, 1e308), (2, 1e-200), (1, 1e305))
__all__ = ["GAP_MIN", "P_MIN", "INVALID_PLANTS", "gap", "p", "flat", "radicand"]


def gap(x):
    return np.sin(x[:, 0])


def p(x, P):
    """p = 2 alpha1 x3 / (L sin^2 x1): the gain of u in F3' = h + p u."""
    with np.errstate(all="ignore"):
        return 2 * alpha1(P) * x[:, 2] / (P[:, 6] * np.sin(x[:, 0]) ** 2)


def flat(x, P):
    with np.errstate(all="ignore"):
        return flat_F(x[:, :3], P)


def radicand(F, P):
    """W = F3 + alpha2 cos F1 = alpha1 x3^2 / sin^2 x1 >= 0: a real current exists."""
    return F[:, 2] + alpha2(P) * np.cos(F[:, 0])
