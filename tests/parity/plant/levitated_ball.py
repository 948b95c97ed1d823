"""The levitated ball, by hand: m x1'' = m g - C x3^2 / x1^2, L x3' = u - R x3."""

import numpy as np

#: the thresholds of the ball's singular set, stated here (generated/ball.h)
GAP_MIN, P_MIN = 1e-6, 1e-6
__all__ = ["GAP_MIN", "P_MIN", "gap", "p", "flat", "radicand"]


def gap(x):
    return x[:, 0]


def p(x, P):
    """p = d(x1''')/du = -2 C x3 / (m L x1^2)."""
    m, C, L = P[:, 0], P[:, 2], P[:, 3]
    with np.errstate(all="ignore"):
        return -2 * C * x[:, 2] / (m * L * x[:, 0] ** 2)


def flat(x, P):
    m, g, C = P[:, 0], P[:, 1], P[:, 2]
    with np.errstate(all="ignore"):
        return np.column_stack([x[:, 0], x[:, 1], g - C * x[:, 2] ** 2 / (m * x[:, 0] ** 2)])


def radicand(F, P):
    """W = g - F3 = C x3^2 / (m x1^2) >= 0: the magnet only pulls."""
    return P[:, 1] - F[:, 2]
