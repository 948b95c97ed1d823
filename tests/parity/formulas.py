"""The plant facts the parity oracle needs, as NumPy functions: the gap, the input gain p,
the flat map and the radicand of the flat inverse, with the C thresholds.

For a plant with a module ``parity/plant/<plant>.py`` they are the formulas typed in
there by hand (the oracle independent of the derivation); for any other plant they are
its declaration (the gap, the thresholds) and its derivation (p, F, W), lambdified.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from maglev_sym.symbolic.flatness import derive

__all__ = ["Formulas", "formulas"]


@dataclass(frozen=True)
class Formulas:
    """``gap(x)``, ``p(x, P)``, ``flat(x, P)`` and ``radicand(F, P)`` on (n, k) arrays
    (radicand >= 0 where a real current exists), the thresholds, where they come from."""

    gap: Callable
    p: Callable
    flat: Callable
    radicand: Callable
    gap_min: float
    p_min: float
    source: str
    #: hand-typed (field, value) making a derived constant of the plant vector invalid
    invalid_plants: tuple = ()


def _columns(fn, n_args):
    """A lambdified ``fn(*columns)`` as ``f(a1, a2, ...)`` of (n, k) arrays."""
    def f(*arrays):
        cols = [c for a in arrays[:n_args] for c in np.asarray(a, dtype=float).T]
        with np.errstate(all="ignore"):
            return fn(*cols)
    return f


def _declared(plant) -> Formulas:
    d = derive(plant)
    X, P, Fs = list(plant.state_symbols), list(plant.params.symbols), list(d.FLAT)
    n = len(X)
    gap = _columns(sp.lambdify(X, plant.gap, "numpy"), 1)
    p = _columns(sp.lambdify(X + P, d.p_state, "numpy"), 2)
    flat1 = _columns(sp.lambdify(X + P, list(d.flat_map), "numpy"), 2)
    W = _columns(sp.lambdify(Fs + P, d.radicand(), "numpy"), 2)

    def flat(x, P_):
        cols = flat1(x, P_)
        return np.column_stack([np.broadcast_to(c, (len(x),)) for c in cols[:n]])

    return Formulas(lambda x: np.broadcast_to(gap(x), (len(x),)), p, flat, W,
                    plant.gap_threshold.value, plant.p_threshold.value, "declared")


@cache
def formulas(plant) -> Formulas:
    """The hand formulas of ``plant`` (``parity/plant/<name>.py``), else the declared ones."""
    mod = f"{__package__}.plant.{plant.name}"
    if importlib.util.find_spec(mod) is None:
        return _declared(plant)
    m = importlib.import_module(mod)
    return Formulas(m.gap, m.p, m.flat, m.radicand, m.GAP_MIN, m.P_MIN, "hand",
                    getattr(m, "INVALID_PLANTS", ()))
