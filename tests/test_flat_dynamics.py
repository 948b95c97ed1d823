"""The flat dynamics (4) of ``maglev_sym.paper.names`` against the plant (1) by hand (issue 15).

``flat_dynamics`` is public API (F' = (F2, F3, h(F) + p(F) u)) but nothing used or
tested it: ``make mutation`` found that ``p u -> p / u`` in it survived.  Here it is
evaluated at F = (x1, x2, x1'') of random states and compared with the time derivative
of F computed by the chain rule from the hand-written plant (``tests/independent.py``).

Mutants killed: any edit of ``PlantDerivation.flat_dynamics`` (h, p or u misplaced,
wrong shift F2, F3) and of the h, p it takes from the derivation.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from independent import angular_acceleration, jerk

from maglev_sym.paper import names as flatness
from maglev_sym.plants import default_plant
from maglev_sym.runtime.parameters import PAPER_PLANT


@pytest.mark.parametrize("branch", [1, -1])
def test_flat_dynamics_is_the_time_derivative_of_F_along_the_plant(rng, branch):
    """Kills mutants of flat_dynamics: F' from (4) equals dF/dt from (1) by hand."""
    plant = default_plant()
    u = sp.Symbol("u_test", real=True)
    Fdot = flatness.flat_dynamics(u, branch)
    params = dict(zip(plant.params.symbols, PAPER_PLANT.as_array()))
    F = sp.symbols("F1 F2 F3", real=True)
    f = sp.lambdify([*F, u], Fdot.subs(params), "numpy")
    n = 200
    x = np.column_stack([rng.uniform(0.2, 1.2, n), rng.uniform(-2, 2, n),
                         branch * rng.uniform(0.5, 8, n)])
    uu = rng.uniform(-30, 30, n)
    acc = angular_acceleration(x, PAPER_PLANT)
    got = np.array([np.asarray(f(x[k, 0], x[k, 1], acc[k], uu[k]), dtype=float).ravel()
                    for k in range(n)])
    want = np.column_stack([x[:, 1], acc, jerk(x, uu, PAPER_PLANT)])
    scale = np.abs(want) + 1.0
    assert np.max(np.abs(got - want) / scale) < 1e-9
