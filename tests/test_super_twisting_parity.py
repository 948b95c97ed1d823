"""C vs SymPy parity of the super_twisting functions (a controller with an internal state):
``super_twisting`` (z', u), ``super_twisting_surface`` (sigma, sigma', V) and the fused
``stage_super_twisting``, at points with sigma of both signs over four decades (kept off
sigma = 0, where sign() switches: tests/tolerances.py) and, for the functions with a
voltage limit, both sides of |u| = umax (the anti-windup switch).
tests/test_codegen.py counts these samplers in its every-function-has-parity check."""

from __future__ import annotations

import numpy as np
import pytest
from sampling import flat_F, plants, stage_inputs, states
from tolerances import assert_parity_with_sympy

N_POINTS = 4000


def gains(rng, n):
    """(k1, k2, lambda1, lambda2), each positive over two decades."""
    return np.column_stack([10.0 ** rng.uniform(-0.5, 1.5, n), 10.0 ** rng.uniform(-0.5, 1.5, n),
                            10.0 ** rng.uniform(-1, 2, n), 10.0 ** rng.uniform(-0.5, 1.5, n)])


def point(rng, n=N_POINTS):
    """(xa, ref, plant, gains) with |sigma| in [1e-3, 10] of either sign."""
    x = states(rng, n)
    plant = plants(rng, n)
    g = gains(rng, n)
    lam1, lam2 = g[:, 2], g[:, 3]
    e1, e2 = rng.normal(0, 0.3, n), rng.normal(0, 1.0, n)
    sigma = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-3, 1, n)
    e = np.column_stack([e1, e2, sigma - lam2 * e2 - lam1 * e1])
    ref = np.column_stack([flat_F(x, plant) - e, rng.uniform(-20, 20, n)])
    z = rng.normal(0, 3.0, n)
    return np.column_stack([x, z]), ref, plant, g


def _umax(xa, ref, plant, g, rng):
    """Half no limit, half a limit within a factor 2 of the unlimited |u| (clipped or not)."""
    from maglev_sym.runtime.bindings import load_library

    u, _ = load_library().batch("super_twisting", xa, ref, plant, g,
                                np.full((len(xa), 1), np.inf))
    lim = np.abs(u[:, -1]) * rng.choice([0.5, 2.0], len(xa))
    lim = np.where(rng.uniform(size=len(xa)) < 0.5, np.inf, np.maximum(lim, 1e-3))
    return lim.reshape(-1, 1)


def _inputs_controller(rng):
    xa, ref, plant, g = point(rng)
    return [xa, ref, plant, g, _umax(xa, ref, plant, g, rng)]


def _inputs_surface(rng):
    return list(point(rng))


def _inputs_stage(rng):
    return stage_inputs(lambda r: list(point(r)))(rng)


INPUTS = {"super_twisting": _inputs_controller, "super_twisting_surface": _inputs_surface,
          "stage_super_twisting": _inputs_stage}


@pytest.mark.parametrize("name", sorted(INPUTS))
def test_parity_c_vs_sympy(lib, specs, rng_factory, name):
    """|C - SymPy| <= PARITY_RTOL * max(|SymPy|, rounding scale) at every point (kills a
    wrong coefficient, sign or branch in the generated C: e.g. |sigma|^(1/2) -> |sigma|)."""
    spec = specs[name]
    args = INPUTS[name](rng_factory(300 + sorted(INPUTS).index(name)))
    assert_parity_with_sympy(lib, spec, name, args)


def test_the_limit_samples_clip_about_half_of_the_limited_points(lib):
    """The parity samples reach both branches of the anti-windup (kills a sampler that
    never clips, which would leave z' = 0 untested)."""
    xa, ref, plant, g, umax = _inputs_controller(np.random.default_rng(3))
    out, _ = lib.batch("super_twisting", xa, ref, plant, g, umax)
    lim = np.isfinite(umax[:, 0])
    clipped = lim & (np.abs(out[:, 1]) == umax[:, 0])
    assert 0.3 < clipped.sum() / lim.sum() < 0.7
    assert np.all(out[clipped, 0] == 0.0)  # anti-windup: z' = 0 while clipped
    assert np.all(np.abs(out[~clipped, 0]) == g[~clipped, 1])  # else z' = -k2 sign(sigma)
