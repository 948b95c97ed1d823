"""Equilibria of a declared plant, evaluated numerically from the derivation.

The equilibrium current and input that hold the flat output at rest at y are derived
once, symbolically (:meth:`maglev_sym.symbolic.flatness.PlantDerivation.equilibrium`),
and lambdified here; every caller (experiments, sweeps, embedded checks, tests) uses
this one function instead of a formula of its own.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from ..plants import get_plant
from .flatness import derive

__all__ = ["equilibrium", "equilibrium_current", "equilibrium_state"]


@cache
def _equilibrium_fn(plant):
    d = derive(plant)
    y = sp.Symbol("y_eq", real=True)
    current, inp = d.equilibrium(y)
    return sp.lambdify([y, plant.params.symbols], [current, inp], modules="numpy")


def equilibrium(output, params=None, plant=None) -> tuple[np.ndarray, np.ndarray]:
    """(current, input) that hold the flat output at rest at ``output`` (arrays allowed).

    Parameters
    ----------
    output : float or array_like
        Flat output value(s) (beam balance: the angle x1, rad).
    params : parameter dataclass, optional
        The plant's parameters (default: the plant's declared defaults).
    plant : str or Plant, optional
        Default: the beam balance.

    Raises
    ------
    ValueError
        Where no real equilibrium exists (beam balance: cos x1 < 0).
    """
    plant = get_plant(plant)
    values = plant.params.defaults if params is None else np.asarray(params.as_array(), float)
    y = np.asarray(output, dtype=float)
    with np.errstate(invalid="ignore"):
        current, inp = _equilibrium_fn(plant)(y, list(values))
    current = np.broadcast_to(np.asarray(current, dtype=float), y.shape)
    bad = ~np.isfinite(current)
    if bad.any():
        first = float(y.reshape(-1)[np.flatnonzero(bad.reshape(-1))[0]])
        raise ValueError(f"no equilibrium of the {plant.name} at output {first:g} "
                         f"({int(bad.sum())} of {bad.size} values): no real current holds it "
                         "at rest")
    inp = np.broadcast_to(np.asarray(inp, dtype=float), y.shape)
    return (current[()] if current.ndim == 0 else current), (inp[()] if inp.ndim == 0 else inp)


def equilibrium_current(angle, params=None, plant=None):
    """The current that holds the flat output at rest at ``angle`` (float or array)."""
    current = equilibrium(angle, params, plant)[0]
    return float(current) if np.ndim(current) == 0 else current


def equilibrium_state(output, params=None, plant=None) -> tuple[float, ...]:
    """The state at rest with the flat output at ``output``: a ready initial state.

    The chain-form states (the flat output's derivatives) are zero and the current is
    the equilibrium current, so a run that starts here starts on the reference's rest
    point without a magic number.

    Parameters
    ----------
    output : float
        Flat output value (beam balance: the angle x1, rad; levitated ball: the gap, m).
    params : parameter dataclass, optional
        The plant's parameters (default: the plant's declared defaults).
    plant : str or Plant, optional
        Default: the beam balance.

    Returns
    -------
    tuple of float
        ``(output, 0, ..., 0, current)``, of the plant's state length.

    Raises
    ------
    ValueError
        If ``output`` is not a finite real number, or no real current holds it at rest.

    Examples
    --------
    >>> import maglev_sym as ms
    >>> x0 = ms.equilibrium_state(0.4)   # (0.4, 0.0, 5.4655...) on the beam balance
    """
    if isinstance(output, bool) or not isinstance(output, (int, float, np.floating, np.integer)):
        raise ValueError(f"output must be a real number, got {output!r}")
    if not np.isfinite(output):
        raise ValueError(f"output must be finite, got {output!r}")
    plant = get_plant(plant)
    current = equilibrium_current(float(output), params, plant)
    return (float(output),) + (0.0,) * (plant.n - 2) + (float(current),)
