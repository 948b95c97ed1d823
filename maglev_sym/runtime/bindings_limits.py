"""Python bindings of the runtime-limit and tick-count time entry points of the C API.

* ``<prefix><ctrl>_limited(x, ref, plant, gains, limits, out)`` (:mod:`maglev_sym.codegen.limits`):
  :func:`call_limited`, with the limits given as a :func:`limits_class` instance, a
  mapping or a sequence ``(gap_min, p_min, u_max, i_min)`` (or the pre-existing
  ``(gap_min, p_min, u_max)``: i_min = 0), checked against the declared ``limits``
  vector (``ValueError`` naming the field and the reason) before the C is called;
* ``<prefix>ref_<name>_ticks(ticks, tick, refp, out)`` (:mod:`maglev_sym.codegen.ticks`):
  :func:`call_ticks`, the reference at t = ticks * tick without forming t in the
  library's precision; ``ticks`` an integer in [0, 2^32 - 1], ``tick`` and ``refp``
  checked against their declared vectors first.

Both take a loaded :class:`~maglev_sym.runtime.bindings.MaglevLibrary` (either precision, any
plant) and raise :class:`~maglev_sym.runtime.bindings.MaglevStatusError` on a nonzero C status.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from functools import cache

import numpy as np

from ..codegen.kinds import LEGACY_LENGTH, limits_vector
from ..codegen.limits import limited_name
from ..plants import default_plant, get_plant
from ..references import REFERENCES, TICK
from .bindings import MaglevStatusError

__all__ = ["limits_class", "limits_values", "call_limited", "call_ticks", "UINT32_MAX",
           "NO_LIMIT"]

#: the largest tick count (``uint32_t``)
UINT32_MAX = 2**32 - 1
#: ``u_max`` meaning "no voltage limit" (``<PREFIX>NO_LIMIT`` = +inf)
NO_LIMIT = math.inf


def _plant(lib):
    return get_plant(lib.manifest["plant"])


def limits_class(plant=None) -> type:
    """The frozen dataclass ``Limits`` of ``plant``'s declared limits vector.

    Parameters
    ----------
    plant : Plant or str, optional
        Default: the default plant.

    Returns
    -------
    type
        ``Limits(gap_min, p_min, u_max, i_min)``, checked on construction
        (``ValueError``); its defaults are the plant's thresholds, ``u_max = inf`` (no
        voltage limit) and ``i_min = 0`` (no current bound).
    """
    return _limits_class(get_plant(plant))  # one class per plant, however it is named


@cache
def _limits_class(p) -> type:
    doc = (f"Physical limits of the ``*_limited`` C entry points ({p.title}): ERR_SINGULAR "
           "below gap_min, ERR_LOW_GAIN below p_min or below i_min (|current|, 0: none), "
           "|u| clipped to u_max (inf: none).")
    return limits_vector(p).make_dataclass(
        "Limits", doc, module=__name__ if p is default_plant() else None)


def limits_values(limits, plant=None) -> np.ndarray:
    """The limits as the C vector, checked against the declaration.

    Parameters
    ----------
    limits : None, Limits, mapping or sequence of float
        None: the defaults; a mapping may give some fields (the others default); a
        sequence gives every field in C order ``(gap_min, p_min, u_max, i_min)``, or the
        first three only (the form from before i_min existed), meaning ``i_min = 0``
        (no current bound).
    plant : Plant or str, optional

    Returns
    -------
    numpy.ndarray
        ``(gap_min, p_min, u_max, i_min)`` as float64.

    Raises
    ------
    ValueError
        A wrong type, length or field name; NaN, 0, negative, subnormal, or an infinite
        gap_min or p_min; an i_min that is NaN, negative, subnormal or infinite (the C
        would return ERR_PARAM).  The message names the field and the violated rule.
    """
    cls = limits_class(plant)
    vec = cls.VECTOR
    if limits is None:
        return cls().as_array()
    if isinstance(limits, cls):
        return limits.as_array()
    if isinstance(limits, Mapping):
        unknown = set(limits) - set(vec.names)
        if unknown:
            raise ValueError(f"limits: unknown fields {sorted(unknown)} (fields: "
                             f"{list(vec.names)})")
        return cls(**limits).as_array()
    if isinstance(limits, (str, bytes)) or not hasattr(limits, "__len__"):
        raise ValueError(f"limits must be None, a Limits, a mapping or a sequence of "
                         f"{len(vec)} numbers {list(vec.names)}, got {limits!r}")
    values = list(np.asarray(limits, dtype=object).reshape(-1)) if isinstance(
        limits, np.ndarray) else list(limits)
    if len(values) == LEGACY_LENGTH:  # (gap_min, p_min, u_max): the later fields default
        values += [f.default for f in vec.fields[LEGACY_LENGTH:]]
    vec.check(values, owner="limits")
    return np.array(values, dtype=float)


def call_limited(lib, controller: str, x, ref, params, gains, limits=None) -> np.ndarray:
    """``<prefix><controller>_limited`` at one point.

    Parameters
    ----------
    lib : MaglevLibrary
        The loaded library (:func:`maglev_sym.runtime.bindings.load_library`).
    controller : str
        A registered controller.
    x : array_like
        The state (a stateful controller: its augmented state (x, z)).
    ref : array_like
        y*, y*', y*'', y*'''.
    params : array_like or PlantParams
        The plant parameters the controller uses.
    gains : array_like or the controller's gains dataclass
    limits : None, Limits, mapping or sequence, optional
        See :func:`limits_values`; checked before the C is called.  A 3-sequence
        ``(gap_min, p_min, u_max)`` (the form before ``i_min``) means ``i_min = 0``.

    Returns
    -------
    numpy.ndarray
        The outputs (``u``; a stateful controller: ``z'`` then ``u``).

    Raises
    ------
    ValueError
        Unknown controller or invalid limits (before the call);
        :class:`~maglev_sym.runtime.bindings.MaglevStatusError` on a nonzero status (3: gap below
        gap_min, 4: |current| below i_min or |p| below p_min...).
    """
    name = limited_name(str(controller))
    if name not in lib.functions:
        raise ValueError(f"no limited entry point for controller {controller!r} (controllers: "
                         f"{sorted(lib.controller_ids)})")
    lim = limits_values(limits, _plant(lib))
    as_arr = [a.as_array() if hasattr(a, "as_array") else a for a in (params, gains)]
    return lib.call(name, x, ref, *as_arr, lim)


def _integer_ticks(ticks) -> int:
    if isinstance(ticks, (bool, np.bool_)) or not isinstance(ticks, (int, np.integer)):
        raise ValueError(f"ticks must be an integer in [0, {UINT32_MAX}], got {ticks!r}")
    if not 0 <= int(ticks) <= UINT32_MAX:
        raise ValueError(f"ticks must be in [0, {UINT32_MAX}] (a uint32_t), got {ticks!r}")
    return int(ticks)


def call_ticks(lib, reference: str, ticks, tick, refp) -> np.ndarray:
    """``<prefix>ref_<reference>_ticks``: the reference and its derivatives at t = ticks * tick.

    Parameters
    ----------
    lib : MaglevLibrary
    reference : str
        A reference with a tick-count entry point (the manifest's ``tick_functions``).
    ticks : int
        The tick count, in [0, 2^32 - 1].
    tick : float
        The tick period, s (a positive normal number).
    refp : array_like or the reference's dataclass
        The reference's parameters.

    Returns
    -------
    numpy.ndarray
        ``(d0, d1, d2, d3)`` in the library's precision.

    Raises
    ------
    ValueError
        An unknown reference, ticks out of range, or a tick or refp violating its
        declaration (before the call); MaglevStatusError on a nonzero status (6: the time
        is not representable).
    """
    m = lib.manifest
    bases = {f["kind"]: f["name"] for f in m.get("tick_functions", [])}
    if reference not in bases:
        raise ValueError(f"no tick-count entry point for reference {reference!r} "
                         f"(references: {sorted(bases)})")
    k = _integer_ticks(ticks)
    TICK.check([tick], owner="tick")
    vals = refp.as_array() if hasattr(refp, "as_array") else refp
    vals = list(np.asarray(vals, dtype=object).reshape(-1))
    REFERENCES[reference].vector.check(vals, owner=reference)
    single = lib.precision == "float"
    prefix = m["float_prefix"] if single else m["prefix"]
    name = prefix + bases[reference].removeprefix(m["prefix"])
    ptr = ctypes.POINTER(ctypes.c_float if single else ctypes.c_double)
    fn = getattr(lib.raw, name)
    fn.argtypes = [ctypes.POINTER(ctypes.c_uint32), ptr, ptr, ptr]
    fn.restype = ctypes.c_int
    n_out = len(lib.functions[f"ref_{reference}"]["outputs"])
    tick_a = np.array([tick], dtype=lib.dtype)
    ref_a = np.ascontiguousarray(np.asarray(vals, dtype=lib.dtype))
    out = np.zeros(n_out, dtype=lib.dtype)
    s = fn(ctypes.byref(ctypes.c_uint32(k)), tick_a.ctypes.data_as(ptr),
           ref_a.ctypes.data_as(ptr), out.ctypes.data_as(ptr))
    if s != 0:
        raise MaglevStatusError(name, s, lib.status_meaning.get(s, "unknown status"))
    return out
