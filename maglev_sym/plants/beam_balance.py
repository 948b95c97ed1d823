"""The beam-balance magnetic levitation plant of the paper, eq. (1).

The only equation taken from the paper as a *definition*; everything else is derived
from it (:mod:`maglev_sym.symbolic.flatness`).  State ``x = (x1, x2, x3)``: beam
angle (rad), angular velocity (rad/s) and coil current (A); input ``u``: coil voltage
(V).  The parameter values are those of Section 4 (``Ce = 9.9081 x ^-6`` read as
9.9081e-6; see docs/ERRATA.md on its units).
"""

from __future__ import annotations

import sympy as sp

from ..spec.vectors import Field, Vector
from .base import Plant, Threshold

__all__ = ["PLANT", "PARAMS", "alpha1", "alpha2"]

PARAMS = Vector("plant", "plant", "plant parameters (Ce, J, l, m, g, r, L, R), SI", [
    # printed as N m^2/A^2, which makes (1) 1/(m s^2) instead of rad/s^2 (docs/ERRATA.md,
    # item 17): the unit that makes (1) consistent includes the lever arm
    Field("Ce", 9.9081e-6, "N m^3/A^2", "Electromagnetic torque constant (printed unit "
          "N m^2/A^2 is inconsistent with (1))", positive=True),
    Field("J", 0.01, "kg m^2", "Moment of inertia of the beam about the pivot", positive=True),
    Field("l", 0.2, "m", "Distance pivot to permanent magnet", positive=True),
    Field("m", 0.6, "kg", "Mass of the beam", positive=True),
    Field("g", 9.81, "m/s^2", "Gravitational acceleration", positive=True),
    Field("r", 0.009, "m", "Distance pivot to centre of mass", positive=True),
    Field("L", 0.2703, "H", "Coil inductance", positive=True),
    Field("R", 4.5, "ohm", "Coil resistance", positive=True),
])
Ce, J, l, m, g, r, L, R = PARAMS.symbols

STATE = (Field("x1", 0.4, "rad", "beam angle"),
         Field("x2", 0.1, "rad/s", "angular velocity"),
         Field("x3", 5.46, "A", "coil current"))
x1, x2, x3 = (f.symbol for f in STATE)
INPUT = Field("u", 1.0, "V", "coil voltage")
u = INPUT.symbol

#: alpha1 = Ce / (J l^2) and alpha2 = m g r / J, as defined after (2)
alpha1 = Ce / (J * l**2)
alpha2 = m * g * r / J


def vector_field() -> sp.Matrix:
    """Right-hand side f(x, u) of plant (1).

    Returns
    -------
    sympy.Matrix
        3x1 column ``(x2, Ce/J (x3/(l sin x1))^2 - m g r cos(x1)/J, (u - R x3)/L)``.
    """
    return sp.Matrix([
        x2,
        Ce / J * (x3 / (l * sp.sin(x1))) ** 2 - m * g * r * sp.cos(x1) / J,
        u / L - R * x3 / L,
    ])


PLANT = Plant(
    name="beam_balance",
    title="beam-balance magnetic levitation system (paper, eq. (1))",
    prefix="maglev_",
    state=STATE,
    input=INPUT,
    params=PARAMS,
    vector_field=vector_field,
    flat_output=x1,
    gap=sp.sin(x1),
    gap_threshold=Threshold(
        "SIN_MIN", 1e-6, "smallest |sin x1| accepted (air gap l*|sin x1| >= 0.2 um at l=0.2 m)"),
    p_threshold=Threshold(
        "P_MIN", 1e-6, "smallest |p| = |2 alpha1 x3 / (L sin^2 x1)| accepted, rad/(V s^3)"),
    texts={"gap": "|sin x1| < {gap_min:g}: the beam reached the magnet (x1 = 0 or pi)",
           "gap_c": "|sin x1| < {prefix}SIN_MIN",
           "domain": "F3 + alpha2 cos F1 < 0"},
    derived_constants={"alpha1": alpha1, "alpha2": alpha2},
    gap_crossable=True,  # x1 = 0 is the horizontal: sin x1 = 0, the beam turns through it
    # the paper's start (Section 4), x3(0) = 0.5 A; tests/test_parameters.py holds it to
    # the printed value (maglev_sym/paper/printed.py), which a plant may not import
    initial_state=(-0.1, 0.0, 0.5),
    flat_units=("rad", "rad/s", "rad/s^2"),
    source="the paper, eq. (1) and Section 4",
    module=__name__,
    # a rig measures the beam's angle (encoder) and the coil current (sense resistor);
    # the angular rate is estimated (maglev_sym/symbolic/observer.py)
    measured=("x1", "x3"),
    # declared, not measured on a rig (docs/FIRMWARE_STEP.md): the beam between
    # mechanical stops at +-1 rad (the paper's references stay within [-0.1, 0.5] rad), a
    # rate far above the references' (below 0.2 rad/s) and the current the 30 V
    # amplifier can drive through R = 4.5 ohm (6.7 A), with margin
    state_range=((-1.0, 1.0), (-20.0, 20.0), (-10.0, 10.0)),
    # about ten times the nested law's omega = 5.5 rad/s (its fastest unsaturated pole)
    observer_bandwidth=50.0,
)
