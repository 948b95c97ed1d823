"""The physical limits as a runtime vector, and the ``<prefix><ctrl>_limited`` entry points.

Today's plain controller functions refuse the singular set with fixed thresholds printed
into the C (``<PREFIX>SIN_MIN`` / ``GAP_MIN`` on the plant's gap, ``<PREFIX>P_MIN`` on the
input gain p) and apply no voltage limit (a stateful controller takes the one-field
``umax``).  The declared ``limits`` vector makes the limits runtime parameters::

    limits = (gap_min, p_min, u_max, i_min)

* ``gap_min`` -- smallest accepted |gap(x)| (the plant's gap: |sin x1| for the beam
  balance, |x1| in m for the levitated ball); below it: ``ERR_SINGULAR``;
* ``p_min`` -- smallest accepted |p| (the input gain of F_n' = h + p u; p is proportional
  to the coil current at a given gap); below it: ``ERR_LOW_GAIN``;
* ``u_max`` -- voltage limit |u| <= u_max, ``+inf`` (``<PREFIX>NO_LIMIT``) for none;
* ``i_min`` -- smallest accepted |x_n| (the coil current, ``plant.current_index``: x3 of
  both plants; its unit, A, is the state's), e.g. a driver's minimum coil current;
  below it: ``ERR_LOW_GAIN``, as the p check; ``0`` for no bound.  Appended last (the
  first three indices keep their meaning; a Python 3-sequence means ``i_min = 0``,
  :data:`LEGACY_LENGTH`).

``gap_min`` and ``p_min`` are positive normal finite numbers, ``u_max`` a positive normal
number or ``+inf``, ``i_min`` 0 or a positive normal finite number (``Field.nonnegative``);
NaN, a zero ``gap_min`` / ``p_min`` / ``u_max``, negative, subnormal (of the precision),
an infinite ``gap_min``, ``p_min`` or ``i_min`` are ``ERR_PARAM`` with nothing written.

Status order of ``<ctrl>_limited``: NULL (7); a non-finite x, ref, plant or gains (1);
invalid plant, gains or limits (2); then, in the guarded kernel, each before anything
that depends on it: |gap| < gap_min (3), |x_n| < i_min (4), |p| < p_min (4); then
overflow (6).  The defaults are the plant's thresholds, ``u_max = +inf`` and
``i_min = 0`` (|x_n| >= 0 holds for every finite state): with them, ``<ctrl>_limited``
returns what ``<ctrl>`` returns, bit for bit (a stateful controller: what it returns
with ``umax = +inf``).

For every registered controller, :func:`limited_specs` adds
``int <prefix><ctrl>_limited(const T *x, const T *ref, const T *plant, const T *gains,
const T *limits, T *out)`` (``x`` the augmented state of a stateful controller): the plain
function's outputs with the voltage clipped to ``u_max`` (u last), its checks made against
the runtime limits (:func:`guard_thresholds`), the current check on the kernel's aux
output :data:`CURRENT_AUX` (x_n itself).  They are ordinary entries of the function
list, so the X-macro, the manifest, the batch variants and the harnesses get them.
"""

from __future__ import annotations

import math
from functools import cache

import sympy as sp

from ..spec.vectors import Field, Vector
from .functions import U_MAX, FunctionSpec, arg_kinds, clip, state_key

__all__ = ["LIMITS_KEY", "LEGACY_LENGTH", "MIN_CURRENT", "CURRENT_AUX", "limits_vector", "limited_specs",
           "guard_thresholds", "limited_name", "gap_unit", "current_field", "c_literal"]

#: the argument kind (and C argument name) of the limits
LIMITS_KEY = "limits"
#: the suffix of the entry points: ``<prefix><ctrl>_limited``
SUFFIX = "_limited"
#: the length of the vector before i_min was appended: a sequence of this length (the
#: pre-existing Python form) is completed with the defaults of the later fields (i_min = 0)
LEGACY_LENGTH = 3
#: the check |x_n| >= limits.i_min (FunctionSpec.checks), on the aux output CURRENT_AUX
MIN_CURRENT = "min_current"
CURRENT_AUX = "current"


def limited_name(controller: str) -> str:
    """The function name (without prefix) of ``controller``'s limited entry point."""
    return f"{controller}{SUFFIX}"


def gap_unit(plant) -> str:
    """The unit of the plant's gap: the state's unit when the gap is a state, else ``1``
    (the beam balance's gap sin x1 is a number)."""
    for f in plant.state:
        if sp.sympify(plant.gap) == f.symbol:
            return f.unit
    return "1"


def current_field(plant):
    """The plant's state field of the coil current (``plant.current_index``)."""
    return plant.state[plant.current_index]


@cache
def limits_vector(plant) -> Vector:
    """The declared limits of ``plant``'s API: (gap_min, p_min, u_max, i_min), defaults
    the plant's thresholds, no voltage limit and no current bound (i_min = 0)."""
    gth, pth = plant.gap_threshold, plant.p_threshold
    p_unit = f"{plant.flat_units[0]}/({plant.input.unit} s^{plant.n})" if plant.flat_units \
        else "1"
    cur = current_field(plant)
    return Vector(LIMITS_KEY, LIMITS_KEY,
                  f"physical limits (gap_min [{gap_unit(plant)}], p_min [{p_unit}], u_max "
                  f"[V], i_min [{cur.unit}]; u_max = +inf (NO_LIMIT): no voltage limit; "
                  "i_min = 0: no current bound)", [
                      Field("gap_min", gth.value, gap_unit(plant),
                            f"{gth.doc} (default {plant.macro_prefix}{gth.name}); |gap| below "
                            "it: ERR_SINGULAR", positive=True,
                            symbol=sp.Symbol("gap_min", positive=True)),
                      Field("p_min", pth.value, p_unit,
                            f"{pth.doc} (default {plant.macro_prefix}{pth.name}); below it: "
                            "ERR_LOW_GAIN", positive=True,
                            symbol=sp.Symbol("p_min", positive=True)),
                      Field("u_max", math.inf, "V",
                            "voltage limit |u| <= u_max; +inf (NO_LIMIT): no limit",
                            positive=True, symbol=U_MAX, infinite=True),
                      # appended last: indices 0-2 keep their meaning
                      Field("i_min", 0.0, cur.unit,
                            f"smallest accepted |{cur.name}| ({cur.doc}); below it: "
                            "ERR_LOW_GAIN; 0: no bound", nonnegative=True,
                            symbol=sp.Symbol("i_min", nonnegative=True))])


def limited_specs(plant, controllers, laws, zdots) -> list[FunctionSpec]:
    """``<ctrl>_limited`` for every controller, in registry order.

    Parameters
    ----------
    plant : Plant
    controllers : iterable of Controller
        The registered controllers.
    laws : dict
        ``{name: law}`` of the derivation (``law.u``, ``law.p``).
    zdots : dict
        ``{name: [(name, z')]}`` of the stateful controllers (the limit enters their
        anti-windup through ``U_MAX``, the symbol of the ``u_max`` field).
    """
    out = []
    for c in controllers:
        xk = state_key(c)
        law = laws[c.name]
        outputs = list(zdots.get(c.name, ())) + [("u", clip(law.u))]
        current = arg_kinds(plant)[xk].symbols[plant.current_index]  # x_n, also of (x, z)
        out.append(FunctionSpec(
            limited_name(c.name), f"{c.doc.rstrip('.')}, with runtime limits: ERR_SINGULAR "
            "below limits.gap_min, ERR_LOW_GAIN below limits.i_min (|current|) or "
            "limits.p_min, u clipped to [-limits.u_max, limits.u_max].",
            [xk, "ref", "plant", c.name, LIMITS_KEY], outputs,
            aux=[(CURRENT_AUX, current), ("p", law.p)],
            checks=[f"gap:{xk}", MIN_CURRENT, "low_gain"], plant=plant))
    return out


def guard_thresholds(spec, tg) -> dict[str, str]:
    """The C spelling of the thresholds of ``spec``'s checks: ``{"gap": .., "low_gain":
    .., MIN_CURRENT: ..}``.

    ``limits[i]`` for a function taking the limits (validated before its kernel runs),
    else the plant's threshold macros of the target's precision (no current bound).
    """
    if LIMITS_KEY in spec.args:
        vec = limits_vector(tg.plant)
        a = LIMITS_KEY
        return {"gap": f"{a}[{vec.index('gap_min')}]", "low_gain": f"{a}[{vec.index('p_min')}]",
                MIN_CURRENT: f"{a}[{vec.index('i_min')}]"}
    return {"gap": f"{tg.tp}{tg.plant.gap_threshold.name}",
            "low_gain": f"{tg.tp}{tg.plant.p_threshold.name}"}


def c_literal(prec, value: float, macro_prefix: str) -> str:
    """A default as a C literal; ``+inf`` is ``<PREFIX>NO_LIMIT`` (spelled, not printed)."""
    if value != math.inf:
        return prec.lit(value)
    # INFINITY is a float: cast in double initializers (-Wdouble-promotion)
    return f"{macro_prefix}NO_LIMIT" if prec.ctype == "float" else f"(double){macro_prefix}NO_LIMIT"
