"""The sliding functions on the sliding surface itself, sigma = 0 exactly.

``make mutation`` found that ``W * sign(sigma) -> W / sign(sigma)`` in the generated
``maglev_k_sliding_surface`` survived: the two agree wherever sign(sigma) = +-1, and no
test evaluated a point with sigma = 0, where sign(sigma) = 0.  Here the reference is the
C's own flat coordinates of the state (``flat_map``), so every error, hence sigma, is
exactly zero; the reaching term W sign(sigma) then vanishes, so the outputs cannot
depend on W (the oracle: the same call with another W).

Mutants killed: a division by sign(sigma), or a sign function that is not 0 at 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from maglev_sym.runtime.parameters import PAPER_PLANT, SlidingGains

STATES = [(0.4, 0.3, 5.0), (-0.6, -0.2, 2.0), (0.9, 0.0, 8.0)]


@pytest.mark.parametrize("name", ["sliding", "sliding_surface"])
@pytest.mark.parametrize("x", STATES)
def test_on_the_surface_the_reaching_gain_does_nothing(lib, name, x):
    plant = PAPER_PLANT.as_array()
    F = lib.call("flat_map", np.array(x), plant)
    ref = np.array([F[0], F[1], F[2], 0.7])
    outs = []
    for W in (20.0, 55.0):
        gains = SlidingGains(W=W).as_array()
        status, out = lib.call_status(name, np.array(x), ref, plant, gains)
        assert status == 0 and np.all(np.isfinite(out)), (name, x, W, status, out)
        outs.append(out)
    if name == "sliding_surface":
        assert outs[0][0] == 0.0  # sigma: the premise, every error exactly zero
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-9)
