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

from .function_spec import FunctionSpec, clip
from .kinds import LIMITS_KEY, arg_kinds, limits_vector, state_key

__all__ = ["MIN_CURRENT", "CURRENT_AUX", "limited_specs", "guard_thresholds", "limited_name",
           "c_literal"]

#: the suffix of the entry points: ``<prefix><ctrl>_limited``
SUFFIX = "_limited"
#: the check |x_n| >= limits.i_min (FunctionSpec.checks), on the aux output CURRENT_AUX
MIN_CURRENT = "min_current"
CURRENT_AUX = "current"


def limited_name(controller: str) -> str:
    """The function name (without prefix) of ``controller``'s limited entry point."""
    return f"{controller}{SUFFIX}"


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
