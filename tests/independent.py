"""Independent references for the closed-loop tests: written by hand, not derived by the package.

Only the *definitions* are restated here, from the paper's text: the plant (1) and the
sinusoidal reference y*(t) = c + a sin(w t) of Section 4.  Nothing is lambdified from
the derivation or read from generated code, so a test comparing the package with these
functions fails if the derivation, the code generator or the simulator is wrong.
"""

from __future__ import annotations

import math

import numpy as np


def plant_rhs(x, u: float, p) -> np.ndarray:
    """Right-hand side of the paper's plant (1), typed in from the paper.

    Parameters
    ----------
    x : sequence of float
        State (x1 rad, x2 rad/s, x3 A).
    u : float
        Coil voltage, V.
    p : PlantParams
        The plant's parameters (Ce, J, l, m, g, r, L, R).

    Returns
    -------
    numpy.ndarray
        ``(x2, Ce/J (x3 / (l sin x1))^2 - m g r cos(x1) / J, (u - R x3) / L)``.
    """
    x1, x2, x3 = (float(v) for v in x)
    acc = p.Ce / p.J * (x3 / (p.l * math.sin(x1))) ** 2 - p.m * p.g * p.r * math.cos(x1) / p.J
    return np.array([x2, acc, (u - p.R * x3) / p.L])


def angular_acceleration(x: np.ndarray, p) -> np.ndarray:
    """x1'' = F3 along rows of states ``x`` (n x 3): the second row of (1), vectorised."""
    x1, x3 = x[:, 0], x[:, 2]
    return p.Ce / p.J * (x3 / (p.l * np.sin(x1))) ** 2 - p.m * p.g * p.r * np.cos(x1) / p.J


def sine_reference(t, c: float, a: float, w: float) -> np.ndarray:
    """y*, y*', y*'', y*''' of y*(t) = c + a sin(w t), columns of an (n x 4) array."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s, co = np.sin(w * t), np.cos(w * t)
    return np.column_stack([c + a * s, a * w * co, -a * w**2 * s, -a * w**3 * co])


def bezier_reference(t, x_i: float, x_f: float, t_i: float, t_f: float) -> np.ndarray:
    """y* = x_i + (x_f - x_i) psi(tau) and its derivatives (n x 4), tau clipped to [0, 1].

    psi(tau) = tau^5 (126 - 420 tau + 540 tau^2 - 315 tau^3 + 70 tau^4), the paper's
    rest-to-rest polynomial; its derivatives come from :class:`numpy.polynomial.Polynomial`.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    psi = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    T = t_f - t_i
    tau = np.clip((t - t_i) / T, 0.0, 1.0)
    cols = [x_i + (x_f - x_i) * psi(tau)]
    for k in (1, 2, 3):
        cols.append((x_f - x_i) * psi.deriv(k)(tau) / T**k)
    return np.column_stack(cols)


def jerk(x: np.ndarray, u: np.ndarray, p) -> np.ndarray:
    """d/dt x1'' along (1) for rows of states ``x`` and inputs ``u``, by the chain rule by hand.

    With a1 = Ce / (J l^2): x1'' = a1 x3^2 / sin^2 x1 - (m g r / J) cos x1, so
    x1''' = 2 a1 x3 x3' / sin^2 x1 - 2 a1 x3^2 cos(x1) x2 / sin^3 x1 + (m g r / J) sin(x1) x2.
    """
    x1, x2, x3 = x[:, 0], x[:, 1], x[:, 2]
    x3dot = (u - p.R * x3) / p.L
    a1 = p.Ce / (p.J * p.l**2)
    return (2 * a1 * x3 * x3dot / np.sin(x1) ** 2
            - 2 * a1 * x3**2 * np.cos(x1) * x2 / np.sin(x1) ** 3
            + p.m * p.g * p.r / p.J * np.sin(x1) * x2)
