"""Physical parameters of the beam-balance maglev plant and controller gains.

Every value is validated when the object is built: a non-positive physical
parameter, a NaN or a gain that violates the conditions of the stability proof
raises :class:`ValueError` naming the field and the reason.

The order of the fields is also the order of the runtime parameter vectors
passed to the generated C code (see ``generated/maglev.h``).
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

import numpy as np

__all__ = [
    "PlantParams",
    "NestedGains",
    "SlidingGains",
    "BezierReference",
    "SineReference",
    "PAPER_PLANT",
    "PAPER_NESTED",
    "PAPER_SLIDING",
]


def _check_finite(obj, names):
    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ValueError(f"{type(obj).__name__}.{name} must be a real number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{type(obj).__name__}.{name} must be finite, got {value!r}")


def _check_finite_positive(obj, names):
    _check_finite(obj, names)
    for name in names:
        value = getattr(obj, name)
        if value <= 0:
            raise ValueError(
                f"{type(obj).__name__}.{name} must be > 0 (a physical magnitude or a gain "
                f"of the stability proof), got {value!r}"
            )


class _Vector:
    """Mixin: conversion to the runtime vector used by the generated C."""

    def as_array(self) -> np.ndarray:
        """Return the fields, in declaration order, as a float64 array."""
        return np.array(astuple(self), dtype=float)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields, in the order of :meth:`as_array`."""
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class PlantParams(_Vector):
    """Physical parameters of plant (1), SI units (values of Section 4).

    Parameters
    ----------
    Ce : float
        Electromagnetic force constant, N m^2 / A^2.
    J : float
        Moment of inertia of the beam about the pivot, kg m^2.
    l : float
        Distance pivot to permanent magnet, m.
    m : float
        Mass of the beam, kg.
    g : float
        Gravitational acceleration, m / s^2.
    r : float
        Distance pivot to centre of mass, m.
    L : float
        Coil inductance, H.
    R : float
        Coil resistance, ohm.
    """

    Ce: float = 9.9081e-6
    J: float = 0.01
    l: float = 0.2
    m: float = 0.6
    g: float = 9.81
    r: float = 0.009
    L: float = 0.2703
    R: float = 4.5

    def __post_init__(self):
        _check_finite_positive(self, self.field_names())

    @property
    def alpha1(self) -> float:
        """alpha1 = Ce / (J l^2), 1/(s^2 A^2) (the magnetic gain of (2))."""
        return self.Ce / (self.J * self.l**2)

    @property
    def alpha2(self) -> float:
        """alpha2 = m g r / J, 1/s^2 (the gravity gain of (2))."""
        return self.m * self.g * self.r / self.J

    def perturbed(self, **relative: float) -> PlantParams:
        """Return a copy with ``name = value * (1 + relative[name])``."""
        unknown = set(relative) - set(self.field_names())
        if unknown:
            raise ValueError(f"unknown plant parameter(s) {sorted(unknown)}")
        values = {n: getattr(self, n) * (1.0 + relative.get(n, 0.0)) for n in self.field_names()}
        return PlantParams(**values)


@dataclass(frozen=True)
class NestedGains(_Vector):
    """Gains of the nested-saturation controller (16), optionally time-scaled.

    Parameters
    ----------
    K : float
        Outer gain K > 0 of (16).
    alpha : float
        Outer saturation level alpha > 0; the correction satisfies |v + q3| <= alpha K.
    beta : float
        Inner saturation level beta > 0.
    omega : float
        Bandwidth scaling omega > 0 (1 reproduces the paper's controller exactly).

    Notes
    -----
    The paper prints the condition (26) as ``alpha > 2 beta``.  What its Step 2/3
    argument needs is that ``|q2| <= beta`` and ``|q1| <= beta`` leave the outer
    saturation unsaturated, i.e. ``alpha K >= 2 beta`` (K is missing in (26), and the
    paper's own gains alpha = 3, beta = 1.5 satisfy it only with equality); see
    ``docs/ERRATA.md``.  This class enforces ``alpha K >= 2 beta``.
    """

    K: float = 1.0
    alpha: float = 3.0
    beta: float = 1.5
    omega: float = 1.0

    def __post_init__(self):
        _check_finite_positive(self, self.field_names())
        # relative tolerance: alpha = 2*lambda, beta = lambda (27) must pass in floating point
        if self.alpha * self.K < 2.0 * self.beta * (1.0 - 1e-12):
            raise ValueError(
                f"NestedGains: alpha*K = {self.alpha * self.K!r} < 2*beta = {2 * self.beta!r}; "
                "the stability argument (corrected condition (26): alpha*K >= 2*beta) needs "
                "|q2| <= beta, |q1| <= beta to leave the outer saturation unsaturated"
            )


@dataclass(frozen=True)
class SlidingGains(_Vector):
    """Gains of the sliding-mode comparison controller (33).

    Parameters
    ----------
    W : float
        Switching gain W > 0 (reaching law sigma' = -W sign(sigma)).
    lambda1, lambda2 : float
        Coefficients of the sliding surface sigma = e3 + lambda2 e2 + lambda1 e1;
        s^2 + lambda2 s + lambda1 is Hurwitz iff both are > 0.
    """

    W: float = 20.0
    lambda1: float = 36.0
    lambda2: float = 24.0

    def __post_init__(self):
        _check_finite_positive(self, self.field_names())


@dataclass(frozen=True)
class BezierReference(_Vector):
    """Rest-to-rest reference x1*(t) = x_i + (x_f - x_i) psi((t - t_i)/(t_f - t_i)).

    psi is the degree-9 polynomial with psi(0) = 0, psi(1) = 1 and vanishing
    derivatives of order 1..4 at both ends; tau is clipped to [0, 1].  The paper
    says only that the beam reaches x_f "after 7 seconds"; we take t_i = 0,
    t_f = 7 s.

    Parameters
    ----------
    x_i, x_f : float
        Initial and final beam angle, rad.
    t_i, t_f : float
        Start and end of the transition, s (t_f > t_i).
    """

    x_i: float = -0.1
    x_f: float = 0.4
    t_i: float = 0.0
    t_f: float = 7.0

    def __post_init__(self):
        _check_finite(self, self.field_names())
        if not self.t_f > self.t_i:
            raise ValueError(f"BezierReference: t_f = {self.t_f} must be > t_i = {self.t_i}")


@dataclass(frozen=True)
class SineReference(_Vector):
    """Sinusoidal reference x1*(t) = c + a sin(w t) (paper: 0.4 + 0.1 sin(pi t / 4)).

    Parameters
    ----------
    c : float
        Offset, rad.
    a : float
        Amplitude, rad.
    w : float
        Angular frequency, rad/s.
    """

    c: float = 0.4
    a: float = 0.1
    w: float = math.pi / 4

    def __post_init__(self):
        _check_finite(self, self.field_names())


PAPER_PLANT = PlantParams()
PAPER_NESTED = NestedGains()
PAPER_SLIDING = SlidingGains()
