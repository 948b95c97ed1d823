"""The classical single-electromagnet levitated ball: the second plant of the pipeline.

State ``x = (x1, x2, x3)``: air gap between the electromagnet's face and the ball (m,
positive downwards, so gravity increases it), the ball's velocity (m/s) and the coil
current (A); input ``u``: coil voltage (V)::

    m x1'' = m g - C x3^2 / x1^2,        L x3' = u - R x3.

The magnet can only pull (the force is ``-C x3^2 / x1^2`` whatever the sign of the
current), so the flat output y = x1 has y'' <= g; the zero gap x1 = 0 is the singular
set of the force.  Everything else (flat map, h, p, inverse, equilibrium) is derived
by :mod:`maglev_sym.symbolic.flatness`, as for the beam balance.

Parameters
----------
The numbers are *representative* of the Quanser MAGLEV teaching rig (a 1-inch,
2.54 cm, steel ball under one electromagnet; coil resistance 10 ohm plus a 1 ohm
current-sense resistor in series).  The remaining values -- ball mass 0.068 kg, coil
inductance 0.4125 H and force constant Km = 6.5308e-5 N m^2/A^2 of F = Km i^2 /
(2 x^2) -- are the published values of that rig's workbook as we recall them; we
could not check them against the document here, so treat them as representative,
not as a calibration of any particular unit.  Two consistency checks that do not
depend on the recollection: a 2.54 cm steel ball (7850 kg/m^3) weighs 0.067 kg, and
the equilibrium current at the nominal 6 mm gap is x1 sqrt(m g / C) = 0.86 A (a few
amperes at most, as for such coils), needing R i = 9.4 V.

* ``C = Km / 2`` (this model writes the force as ``C i^2 / x^2``);
* ``R = 11 ohm``: the coil and the sense resistor, both in the voltage loop.
"""

from __future__ import annotations

import math

import sympy as sp

from ..spec.vectors import Field, Vector
from .base import Plant, Threshold

__all__ = ["PLANT", "PARAMS", "NOMINAL_GAP"]

PARAMS = Vector("plant", "plant", "plant parameters (m, g, C, L, R), SI", [
    Field("m", 0.068, "kg", "Mass of the ball", positive=True),
    Field("g", 9.81, "m/s^2", "Gravitational acceleration", positive=True),
    Field("C", 3.2654e-5, "N m^2/A^2", "Force constant: magnetic force C x3^2 / x1^2",
          positive=True),
    Field("L", 0.4125, "H", "Coil inductance", positive=True),
    Field("R", 11.0, "ohm", "Coil resistance plus the series current-sense resistor",
          positive=True),
])
m, g, C, L, R = PARAMS.symbols

#: the nominal operating gap, m (the rig's usual set point)
NOMINAL_GAP = 0.006
_m, _g, _C, _L, _R = PARAMS.defaults
#: nominal state default: at rest at the nominal gap, with the current whose force
#: balances the weight (m g = C i^2 / x1^2); only a default, the derivation does not use it
_I_NOMINAL = NOMINAL_GAP * math.sqrt(_m * _g / _C)

STATE = (Field("x1", NOMINAL_GAP, "m", "air gap, magnet face to ball (positive downwards)"),
         Field("x2", 0.0, "m/s", "ball velocity (downwards)"),
         Field("x3", _I_NOMINAL, "A", "coil current"))
x1, x2, x3 = (f.symbol for f in STATE)
INPUT = Field("u", _R * _I_NOMINAL, "V", "coil voltage")
u = INPUT.symbol


def vector_field() -> sp.Matrix:
    """Right-hand side f(x, u) of the levitated ball.

    Returns
    -------
    sympy.Matrix
        3x1 column ``(x2, g - C x3^2 / (m x1^2), (u - R x3) / L)``.
    """
    return sp.Matrix([
        x2,
        g - C * x3**2 / (m * x1**2),
        u / L - R * x3 / L,
    ])


PLANT = Plant(
    name="levitated_ball",
    title="single-electromagnet levitated ball",
    prefix="ball_",
    state=STATE,
    input=INPUT,
    params=PARAMS,
    vector_field=vector_field,
    flat_output=x1,
    gap=x1,
    gap_threshold=Threshold(
        "GAP_MIN", 1e-6, "smallest |x1| accepted, m (the ball 1 um from the magnet face)"),
    p_threshold=Threshold(
        "P_MIN", 1e-6, "smallest |p| = |2 C x3 / (m L x1^2)| accepted, m/(V s^3)"),
    texts={"gap": "|x1| < {gap_min:g} m: the ball reached the magnet (zero air gap)",
           "gap_c": "|x1| < {prefix}GAP_MIN",
           "domain": "F3 > g (the magnet only pulls: the ball cannot fall faster than g)"},
    reference_defaults={
        # 6 mm +- 1 mm at 0.5 Hz: within the rig's 14 mm travel, away from the magnet
        "sine": (NOMINAL_GAP, 0.001, 3.141592653589793),
        # rest to rest from 8 mm up to 5 mm in one second
        "bezier": (0.008, 0.005, 0.0, 1.0),
    },
    gain_defaults={
        # nested: triple closed-loop pole at -omega = -20 rad/s in the unsaturated region
        # ((s + omega)^3); saturation levels in metres: beta = 1 mm, alpha K = 2 beta
        "nested": (1.0, 0.002, 0.001, 20.0),
        # sliding: surface s^2 + 40 s + 400 = (s + 20)^2, the same bandwidth; W in m/s^3
        "sliding": (2.0, 400.0, 40.0),
        # baselines at the same bandwidth (docs/CONTROLLERS.md): linearizing (s + 20)^3;
        # boundary layer (s + W/phi)(s + 20)^2 with W/phi = 20 and phi = beta omega^2;
        # LQR at the 6 mm gap, Q = diag(1 /m^2, 0, 0), R = 1 (controllers/lqr.py: no LQR
        # of that family decays slower than R/L = 26.7 rad/s)
        "linearizing": (8000.0, 1200.0, 60.0),
        "sliding_bl": (8.0, 0.4, 400.0, 40.0),
        "lqr": (-9887.370534821786, -172.9047528126909, 47.17673017926004),
        # nested saturation with integral action: four poles at -omega = -20 rad/s
        # unsaturated ((s + omega)^4); levels in metres, alpha K > 2 beta, beta > 2 gamma
        "nested_integral": (1.0, 0.003, 0.0012, 0.0005, 20.0),
        # super-twisting on the surface (s + 20)^2: super_twisting.gains_for_bandwidth(20,
        # beta = 1 mm), L = beta omega^4 = 160 m/s^4, k1 = 2 sqrt(L), k2 = 2 L
        "super_twisting": (25.298221281347036, 320.0, 400.0, 40.0),
        # integral-action baselines: linearizing_integral (s + 20)^4 (the nested_integral's
        # omega); lqi = lqi.lqi_gains(lqi.BRYSON_BALL), Bryson's weights at the 6 mm gap
        "linearizing_integral": (160000.0, 32000.0, 2400.0, 80.0),
        "lqi": (-61042.97979759027, -1018.5325329752485, 140.47783619352973,
                -300000.0000000004),
    },
    flat_units=("m", "m/s", "m/s^2"),
    source="representative parameters of the Quanser MAGLEV teaching rig (see the "
           "module docstring and docs/LEVITATED_BALL.md)",
    module=__name__,
    # the rig measures the gap (optical sensor) and the current (the sense resistor)
    measured=("x1", "x3"),
    # declared (docs/FIRMWARE_STEP.md): the gap within the rig's 14 mm travel (the zero
    # gap itself is the C API's ERR_SINGULAR), a speed of 2 m/s (a free fall over the
    # whole travel reaches 0.52 m/s) and the 30 V amplifier's current through 11 ohm
    # (2.7 A) with margin
    state_range=((0.0, 0.014), (-2.0, 2.0), (-5.0, 5.0)),
    # five times the declared bandwidth omega = 20 rad/s
    observer_bandwidth=100.0,
)
