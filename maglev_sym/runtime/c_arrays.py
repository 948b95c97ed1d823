"""Checks of the bindings' array and count arguments (no ctypes: see tests/test_layout.py).

Used by :mod:`maglev_sym.runtime.bindings`; kept apart so that the bindings module stays small.
"""

from __future__ import annotations

import numpy as np

from .arguments import C_LONG_MAX

__all__ = ["SIM_ARRAYS", "step_count", "as_c_array"]

#: the simulator's input arrays, in argument order (for messages)
SIM_ARRAYS = ("x0", "plant_sim", "plant_ctrl", "gains", "refp")


def step_count(value, name: str) -> int:
    """A step count of the simulator: an integer (or integral float) in [0, C_LONG_MAX]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                    np.floating)):
        raise ValueError(f"simulate: {name} must be an integer, got {value!r}")
    if not (value == value and 0 <= value <= C_LONG_MAX and float(value) == int(value)):
        raise ValueError(f"simulate: {name} must be an integer in [0, {C_LONG_MAX}] (a C "
                         f"long), got {value!r}")
    return int(value)


def as_c_array(a, n_cols: int, n_rows: int | None = None, dtype=np.float64) -> np.ndarray:
    """``a`` as a C-contiguous array of ``n_cols`` values, or of shape ``(n_rows, n_cols)``;
    ValueError if it has another size."""
    arr = np.ascontiguousarray(np.asarray(a, dtype=dtype))
    if n_rows is None:
        arr = arr.reshape(-1)
        if arr.size != n_cols:
            raise ValueError(f"expected {n_cols} values, got {arr.size}")
    else:
        arr = arr.reshape(n_rows, -1) if arr.size == n_rows * n_cols else arr
        if arr.shape != (n_rows, n_cols):
            raise ValueError(f"expected shape ({n_rows}, {n_cols}), got {np.shape(a)}")
    return arr
