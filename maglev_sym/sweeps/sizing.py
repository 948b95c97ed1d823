"""How much memory a sweep's run table needs, checked before the table is expanded.

:data:`~.definition.MAX_RUNS` bounds the run count whatever the machine (checked when a
:class:`~.definition.Sweep` is built); :func:`check_memory` bounds it by this machine's
available memory, before :func:`~.expand.expand` allocates anything.
"""

from __future__ import annotations

import os

from .definition import AXIS_NAMES, OUTPUT_COLUMNS, STRING_COLUMNS, Sweep

__all__ = ["table_bytes", "available_memory", "check_memory", "MEMORY_FRACTION"]

#: the run table may use at most this share of the available memory (the rest is for the
#: transient copies: outcome strings, the chunks in flight, the CSV rows being formatted)
MEMORY_FRACTION = 0.5
_STR_BYTES = 4 * 16  # a numpy unicode cell of up to 16 characters
_PER_ROW_TRANSIENT = 120  # status.tolist() and the object arrays of outcome_of, per row


def table_bytes(sweep: Sweep) -> int:
    """Estimated peak bytes of the run table of ``sweep`` (inputs, metrics, outcomes).

    An upper estimate from the column count, not a measurement: every input column
    that can appear, 8 bytes a number, 64 bytes a string cell, the metric arrays and
    the per-row temporaries of the outcome computation.
    """
    n_num = 2 + len(AXIS_NAMES) + 6 + 1 + sum(c not in STRING_COLUMNS for c in OUTPUT_COLUMNS)
    n_str = len(STRING_COLUMNS)
    return sweep.n_runs * (8 * n_num + _STR_BYTES * n_str + _PER_ROW_TRANSIENT)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux: MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(sweep: Sweep) -> int:
    """Refuse, before expansion, a sweep whose table would not fit; return its estimate.

    Raises
    ------
    ValueError
        The estimated table (:func:`table_bytes`) exceeds :data:`MEMORY_FRACTION` of the
        available memory (no check where that is unknown).
    """
    need = table_bytes(sweep)
    avail = available_memory()
    if avail is not None and need > MEMORY_FRACTION * avail:
        raise ValueError(
            f"the sweep has {sweep.n_runs} runs; its run table needs about {need / 1e9:.3g} GB, "
            f"more than {MEMORY_FRACTION:.0%} of the {avail / 1e9:.3g} GB of memory available; "
            "split it into smaller sweeps")
    return need
