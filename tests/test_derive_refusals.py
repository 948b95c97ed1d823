"""``derive`` refuses plants it does not support (found by ``make mutation``).

The chain-form check of :func:`maglev_sym.symbolic.flatness.derive` (F_k = x_k for
k < n) was never exercised: weakening it to k < n - 1 survived, because both registered
plants are chain-form.  Here a plant whose F2 = x2 + x1 is not x2 must be refused.

Mutant killed: ``range(n - 1) -> range(n - 2)`` (and any edit that skips the check).
"""

from __future__ import annotations

import dataclasses

import pytest
import sympy as sp

from maglev_sym.plants import default_plant
from maglev_sym.symbolic.flatness import derive


def test_a_plant_that_is_not_chain_form_is_refused():
    """F2 = x1' = x2 + x1 != x2: the inverse of derive would be wrong, so it must refuse."""
    beam = default_plant()
    x1, x2, _ = beam.state_symbols
    f = beam.vector_field()

    def skewed():
        return sp.Matrix([x2 + x1, f[1], f[2]])

    plant = dataclasses.replace(beam, name="skewed_beam", vector_field=skewed)
    with pytest.raises(NotImplementedError, match="chain-form"):
        derive(plant)
