"""Checking the arguments of :func:`maglev_sym.runtime.simulation.simulate` before any C call.

Every check raises :class:`ValueError` naming the argument and saying why; none
substitutes a default (only ``None`` means "the default").  Real numbers are Python
``int``/``float``, NumPy integer and floating scalars and 0-d real arrays; ``bool``,
strings, complex numbers, arrays of another shape, NaN and infinities are refused.

The run's size is checked too: its number of RK4 steps must fit a C ``long`` (the
simulator's type) and its logs must fit in memory (:func:`check_run_size`), so that a
typo such as ``t_final=1e9`` is an immediate, clear error instead of a ``MemoryError``
or a wrapped integer.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

__all__ = ["real", "real_vector", "real_values", "name_of", "instance_of", "n_steps_of", "hold_of",
           "step_count", "check_run_size", "C_LONG_MAX", "LOG_MEMORY_FRACTION",
           "SMALL_RUN_BYTES", "log_bytes", "memory_limit"]

#: largest C ``long`` (the simulator's step count and hold period are C longs)
C_LONG_MAX = int(np.iinfo(np.dtype("l")).max)
#: a run's logs may use at most this fraction of the physical memory available now
LOG_MEMORY_FRACTION = 0.5
#: runs whose logs are smaller than this are not checked against memory (no sysconf call)
SMALL_RUN_BYTES = 64 * 2**20
#: the limit used where the OS does not report its memory (os.sysconf unavailable)
FALLBACK_MEMORY_LIMIT = 4 * 2**30

_FAST = (float, int)  # exact types: a bool is not one of them


def _describe(value) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def real(value, name: str, *, minimum: float | None = None, strict: bool = True,
         unit: str = "") -> float:
    """``value`` as a finite float, checked.

    Parameters
    ----------
    value : real number
        ``int``, ``float``, NumPy integer/floating scalar or 0-d real array.
    name : str
        The argument's name, for the message.
    minimum : float, optional
        Lower bound; ``strict`` makes it exclusive (``> minimum``), else ``>= minimum``.
    unit : str
        Shown in the message (``"s"``, ``"V"``).

    Raises
    ------
    ValueError
        ``value`` is a bool, a string, complex, an array of another shape, NaN, infinite,
        or out of range.
    """
    if type(value) in _FAST:
        try:
            v = float(value)
        except OverflowError:  # an int beyond the float range
            raise ValueError(f"{name} must be a finite real number, got {_describe(value)}"
                             ) from None
    elif isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got the bool {value!r}")
    elif isinstance(value, numbers.Real):
        v = float(value)
    elif isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
        v = float(value)
    else:
        raise ValueError(f"{name} must be a real number, got {_describe(value)}")
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    if minimum is not None and not (v > minimum if strict else v >= minimum):
        op = ">" if strict else ">="
        raise ValueError(f"{name} must be {op} {minimum:g}{' ' + unit if unit else ''}, "
                         f"got {v!r}")
    return v


def real_values(value, name: str, n: int, labels: str = "") -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite Python floats (see :func:`real_vector`)."""
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ValueError(f"{_what(name, n, labels)}, got {len(value)} values: {value!r}")
        out = []
        for i, v in enumerate(value):
            if type(v) is float:
                if not math.isfinite(v):
                    raise ValueError(f"{_what(name, n, labels)}, got {list(value)}")
                out.append(v)
            else:
                out.append(real(v, f"{name}[{i}]"))
        return tuple(out)
    return tuple(real_vector(value, name, n, labels).tolist())


def _what(name, n, labels):
    return f"{name} must be {n} finite real numbers" + (f" ({labels})" if labels else "")


def real_vector(value, name: str, n: int, labels: str = "") -> np.ndarray:
    """``value`` as a new float64 array of shape ``(n,)``, every entry finite.

    A list or tuple of real numbers (see :func:`real`) or a real array of shape ``(n,)``;
    ``labels`` (e.g. ``"x1 rad, x2 rad/s, x3 A"``) is shown in the message.
    """
    if isinstance(value, (list, tuple)):
        return np.array(real_values(value, name, n, labels))
    what = _what(name, n, labels)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise ValueError(f"{what}, got an array of dtype {value.dtype}")
        if value.shape != (n,):
            raise ValueError(f"{what}, got an array of shape {value.shape}")
        arr = np.array(value, dtype=float)  # a copy: the caller may change theirs
        if not np.isfinite(arr).all():
            raise ValueError(f"{what}, got {arr.tolist()}")
        return arr
    raise ValueError(f"{what} (a list, tuple or 1-D array), got {_describe(value)}")


def name_of(value, name: str, choices) -> str:
    """``value`` if it is one of the strings ``choices``; else a ValueError listing them."""
    if type(value) is not str or value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {_describe(value)}")
    return value


def instance_of(value, cls: type, name: str, default_text: str = "the defaults"):
    """``value`` if it is a ``cls`` (None is handled by the caller); else a ValueError."""
    if not isinstance(value, cls):
        raise ValueError(f"{name} must be a {cls.__name__} (or None for {default_text}), "
                         f"got {_describe(value)}")
    return value


def n_steps_of(t_final, dt) -> int:
    """Number of RK4 steps of a run; ValueError unless ``t_final`` is a multiple of ``dt``
    and the count fits a C ``long``."""
    if type(dt) is float and type(t_final) is float and 0.0 < dt < math.inf and \
            0.0 <= t_final < math.inf and t_final <= dt * 1e15:  # the common case, fast
        n = round(t_final / dt)
        if abs(n * dt - t_final) <= 1e-9 * t_final:
            return n
    dt = real(dt, "dt", minimum=0.0, unit="s")
    t_final = real(t_final, "t_final", minimum=0.0, strict=False, unit="s")
    ratio = t_final / dt
    if not ratio <= C_LONG_MAX:  # also catches inf (1e300 / 1e-300)
        raise ValueError(f"t_final / dt = {ratio:.4g} steps is more than the simulator's "
                         f"limit {C_LONG_MAX} (a C long); t_final = {t_final!r} s, "
                         f"dt = {dt!r} s")
    n = round(ratio)
    # relative to t_final (not absolute: t_final = 5e-10 with dt = 1 ms is no multiple, not
    # a run of 0 steps; only t_final = 0 is 0 steps)
    if abs(n * dt - t_final) > 1e-9 * t_final:
        raise ValueError(f"t_final = {t_final} is not a multiple of dt = {dt}")
    return n


def hold_of(sample_period, dt, t_final=None) -> int:
    """Zero-order-hold period in steps (0: continuous-time control, ``sample_period=None``).

    ``sample_period`` must be a multiple of ``dt``, and, when ``t_final > 0`` is given, at
    most ``t_final`` (a longer period holds the first input for the whole run: almost
    always a unit slip, such as milliseconds given as seconds).
    """
    if sample_period is None:
        return 0
    ts = real(sample_period, "sample_period", minimum=0.0, unit="s")
    dt = real(dt, "dt", minimum=0.0, unit="s")
    if t_final is not None and t_final > 0 and ts > t_final * (1 + 1e-12):
        raise ValueError(f"sample_period = {ts!r} s is longer than the run (t_final = "
                         f"{t_final!r} s): the first input would be held throughout")
    ratio = ts / dt
    if not ratio <= C_LONG_MAX:
        raise ValueError(f"sample_period / dt = {ratio:.4g} steps is more than the "
                         f"simulator's limit {C_LONG_MAX} (a C long)")
    k = round(ratio)
    if k < 1 or abs(k * dt - ts) > 1e-9 * ts:
        raise ValueError(f"sample_period = {ts} must be a multiple of dt = {dt}")
    return k


def step_count(value, name: str) -> int:
    """A step count of the simulator: an integer (or integral float) in [0, C_LONG_MAX]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                    np.floating)):
        raise ValueError(f"simulate: {name} must be an integer, got {value!r}")
    if not (value == value and 0 <= value <= C_LONG_MAX and float(value) == int(value)):
        raise ValueError(f"simulate: {name} must be an integer in [0, {C_LONG_MAX}] (a C "
                         f"long), got {value!r}")
    return int(value)


def log_bytes(n_steps: int, nx: int) -> int:
    """Bytes of the logs of a run of ``n_steps`` steps (t, u, x1_ref, energy and the state,
    float64, one row per step from t = 0)."""
    return (n_steps + 1) * (4 + nx) * 8


def memory_limit() -> int:
    """The largest log a run may allocate: :data:`LOG_MEMORY_FRACTION` of the physical
    memory available now (``os.sysconf``), or :data:`FALLBACK_MEMORY_LIMIT`."""
    try:
        page = os.sysconf("SC_PAGE_SIZE")
        try:
            pages = os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError):
            pages = os.sysconf("SC_PHYS_PAGES")
        if page > 0 and pages > 0:
            return int(LOG_MEMORY_FRACTION * page * pages)
    except (ValueError, OSError, AttributeError):
        pass
    return FALLBACK_MEMORY_LIMIT


def check_run_size(n_steps: int, nx: int) -> None:
    """Raise ValueError if the logs of the run do not fit in memory (see :func:`memory_limit`)."""
    need = log_bytes(n_steps, nx)
    if need < SMALL_RUN_BYTES:
        return
    limit = memory_limit()
    if need > limit:
        raise ValueError(f"the run has {n_steps} steps, whose logs need {need / 2**30:.3g} GiB "
                         f"({need} bytes), more than {LOG_MEMORY_FRACTION:.0%} of the memory "
                         f"available ({limit / 2**30:.3g} GiB); shorten t_final or "
                         "enlarge dt (or use maglev_sym.sweeps for metrics only)")
