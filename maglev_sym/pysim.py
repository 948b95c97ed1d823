"""Reference simulator in Python: NumPy/math on lambdified SymPy expressions.

It follows exactly the conventions of the C simulator (``csrc/maglev_sim.c``):
the same RK4 stages, the same logging, the same admissibility checks and the
same stop reasons, so tests can compare the two step by step (SIL).  It is slow
and meant for verification, not for production runs.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import sympy as sp

from . import controllers, references
from .codegen.render import STATUS_CODES, THRESHOLDS
from .model import PLANT_SYMBOLS, STATE, t, u, vector_field

__all__ = ["lambdified", "simulate_python", "STATUS", "BLOWUP"]

STATUS = {name: val for name, val, _ in STATUS_CODES}
STATUS.update({"MAGLEV_SIM_BLOWUP": 8, "MAGLEV_SIM_BADARG": 9})
BLOWUP = 1e6
SIN_MIN = THRESHOLDS["MAGLEV_SIN_MIN"][0]
P_MIN = THRESHOLDS["MAGLEV_P_MIN"][0]


class _Stop(Exception):
    def __init__(self, code):
        self.code = code


@cache
def lambdified(form: str = "derived") -> dict:
    """Scalar callables of the plant, references and controllers (built once)."""
    X, Pp, REF = list(STATE), list(PLANT_SYMBOLS), list(controllers.REF)
    Gn, Gs = list(controllers.NESTED_GAIN_SYMBOLS), list(controllers.SLIDING_GAIN_SYMBOLS)
    nested, sliding = controllers.nested_saturation(form), controllers.sliding_mode(form)

    def lam(args, expr):
        return sp.lambdify(args, expr, modules="math", cse=True)

    return {
        "plant": lam([X, [u], Pp], list(vector_field())),
        "bezier": lam([[t], list(references.BEZIER_SYMBOLS)], references.bezier()),
        "sine": lam([[t], list(references.SINE_SYMBOLS)], references.sine()),
        "nested": lam([X, REF, Pp, Gn], [nested["u"], nested["p"]]),
        "sliding": lam([X, REF, Pp, Gs], [sliding["u"], sliding["p"]]),
    }


def crossed_zero_current(x_from, x_to) -> bool:
    """True if x3 (the sign of p) flipped while sin x1 did not: p passed through 0.

    Continuous-time control only; see ``crossed_zero_current`` in maglev_sim.c.
    """
    x3_flip = (x_from[2] > 0.0) != (x_to[2] > 0.0)
    gap_flip = math.floor(x_from[0] / math.pi) != math.floor(x_to[0] / math.pi)
    return x3_flip and not gap_flip


def _finite(v):
    return all(math.isfinite(a) for a in v)


def simulate_python(controller, reference, x0, plant_sim, plant_ctrl, gains, refp, dt, n_steps,
                    hold=0, u_max=None, form="derived"):
    """Python twin of ``maglev_simulate``; returns (status, t, x, u, xref, energy, t_stop)."""
    fns = lambdified(form)
    ctrl, ref = fns[controller], fns[reference]
    plant_sim, plant_ctrl = list(map(float, plant_sim)), list(map(float, plant_ctrl))
    gains, refp = list(map(float, gains)), list(map(float, refp))
    limit = u_max if (u_max is not None and u_max > 0 and math.isfinite(u_max)) else None

    def control(x, tt):
        r = ref([tt], refp)
        if not _finite(x) or not _finite(r):
            raise _Stop(STATUS["MAGLEV_ERR_NONFINITE"])
        if abs(math.sin(x[0])) < SIN_MIN:
            raise _Stop(STATUS["MAGLEV_ERR_SINGULAR"])
        try:
            uu, p = ctrl(x, r, plant_ctrl, gains)
        except (ValueError, ZeroDivisionError):  # math domain error: only the printed p of (7)
            raise _Stop(STATUS["MAGLEV_ERR_NONFINITE"]) from None
        if not abs(p) >= P_MIN:
            raise _Stop(STATUS["MAGLEV_ERR_LOW_GAIN"])
        if not (math.isfinite(uu) and math.isfinite(p)):
            raise _Stop(STATUS["MAGLEV_ERR_OVERFLOW"])
        if limit is not None:
            uu = min(max(uu, -limit), limit)
        if not abs(uu) <= BLOWUP:
            raise _Stop(STATUS["MAGLEV_SIM_BLOWUP"])
        return uu, r[0]

    def plant(x, uu):
        if not _finite(x):
            raise _Stop(STATUS["MAGLEV_ERR_NONFINITE"])
        if abs(math.sin(x[0])) < SIN_MIN:
            raise _Stop(STATUS["MAGLEV_ERR_SINGULAR"])
        out = fns["plant"](x, [uu], plant_sim)
        if not _finite(out):
            raise _Stop(STATUS["MAGLEV_ERR_OVERFLOW"])
        return out

    T, Xs, U, XR, E = [], [], [], [], []
    x = [float(v) for v in x0]
    energy, status, t_stop, u_held = 0.0, 0, 0.0, 0.0
    for step in range(n_steps + 1):
        tk = step * dt
        t_stop = tk
        try:
            if not math.isfinite(x[0]) or not (abs(x[1]) <= BLOWUP and abs(x[2]) <= BLOWUP):
                raise _Stop(STATUS["MAGLEV_SIM_BLOWUP"] if _finite(x)
                            else STATUS["MAGLEV_ERR_NONFINITE"])
            if hold == 0 or step % hold == 0:
                u0, xr = control(x, tk)
                u_held = u0
            else:
                u0, xr = u_held, ref([tk], refp)[0]
            k1 = plant(x, u0)
        except _Stop as s:
            status = s.code
            break
        T.append(tk)
        Xs.append(list(x))
        U.append(u0)
        XR.append(xr)
        E.append(energy)
        if step == n_steps:
            break
        ks, us_all = [k1], [u0]
        try:
            for c in (0.5, 0.5, 1.0):
                xs = [x[i] + c * dt * ks[-1][i] for i in range(3)]
                t_stop = tk + c * dt
                if hold == 0 and crossed_zero_current(x, xs):
                    raise _Stop(STATUS["MAGLEV_ERR_LOW_GAIN"])
                us = control(xs, tk + c * dt)[0] if hold == 0 else u_held
                ks.append(plant(xs, us))
                us_all.append(us)
        except _Stop as s:
            status = s.code
            break
        e_step = 0.0  # the step's energy counts only if the whole step succeeds
        for wi, ui in zip((1.0, 2.0, 2.0, 1.0), us_all):
            e_step += dt * wi * ui * ui / 6.0
        xn = [x[i] + dt / 6.0 * (ks[0][i] + 2.0 * ks[1][i] + 2.0 * ks[2][i] + ks[3][i])
              for i in range(3)]
        if hold == 0 and crossed_zero_current(x, xn):
            status, t_stop = STATUS["MAGLEV_ERR_LOW_GAIN"], tk + dt
            break
        x = xn
        energy += e_step
    return (status, np.array(T), np.array(Xs).reshape(-1, 3), np.array(U), np.array(XR),
            np.array(E), t_stop)
