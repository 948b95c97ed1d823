"""C vs SymPy parity of the nested_integral functions (the checked API of a controller with
an internal state): ``nested_integral`` (u, z'), ``nested_integral_lyapunov`` and the fused
``stage_nested_integral``, at points that straddle every saturation corner and, for the
functions with a voltage limit, both sides of |u| = umax (the anti-windup switch).
tests/test_codegen.py counts these samplers in its every-function-has-parity check."""

from __future__ import annotations

import numpy as np
import pytest
from sampling import flat_F, plants, stage_inputs, states
from tolerances import assert_parity_with_sympy

N_POINTS = 4000
T4 = np.array([[1.0, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]])


def _gains(rng, n):
    gamma = rng.uniform(0.05, 2.0, n)
    beta = 2 * gamma * rng.uniform(1.001, 3.0, n)
    K = rng.uniform(0.2, 5.0, n)
    alpha = 2 * beta / K * rng.uniform(1.001, 3.0, n)
    return np.column_stack([K, alpha, beta, gamma, rng.uniform(0.5, 8.0, n)])


def _point(rng):
    """(xa, ref, plant, gains): y near the saturation corners (|y1| ~ gamma,
    |y2 + s1| ~ beta, |y3 + s2| ~ alpha K) or spread over decades."""
    n = N_POINTS
    x = states(rng, n)
    plant = plants(rng, n)
    g = _gains(rng, n)
    K, alpha, beta, gamma, w = g.T
    y = rng.uniform(-5, 5, (n, 4)) * 10.0 ** rng.uniform(-3, 1, (n, 1))
    c = n // 2
    sgn = rng.choice([-1.0, 1.0], (c, 3))
    near = 1 + rng.uniform(-1e-3, 1e-3, (c, 3))
    y[:c, 0] = sgn[:, 0] * gamma[:c] * near[:, 0]
    s1 = np.clip(y[:c, 0], -gamma[:c], gamma[:c])
    y[:c, 1] = sgn[:, 1] * beta[:c] * near[:, 1] - s1
    s2 = np.clip(y[:c, 1] + s1, -beta[:c], beta[:c])
    y[:c, 2] = sgn[:, 2] * (alpha * K)[:c] * near[:, 2] - s2
    zeta = np.linalg.solve(T4, y.T).T
    e = zeta[:, 1:] * np.column_stack([np.ones(n), w, w**2])
    ref = np.column_stack([flat_F(x, plant) - e, rng.uniform(-20, 20, n)])
    return np.column_stack([x, zeta[:, 0] / w]), ref, plant, g


def _inputs_controller(rng):
    xa, ref, plant, g = _point(rng)
    return [xa, ref, plant, g, _umax(rng, xa, ref, plant, g)]


def _umax(rng, xa, ref, plant, g):
    """Half no limit, half a limit within a factor 2 of the unlimited |u| (clipped or not)."""
    from maglev_sym.runtime.bindings import load_library

    u, _ = load_library().batch("nested_integral", xa, ref, plant, g,
                                np.full((len(xa), 1), np.inf))
    lim = np.abs(u[:, -1]) * rng.choice([0.5, 2.0], len(xa))
    lim = np.where(rng.uniform(size=len(xa)) < 0.5, np.inf, np.maximum(lim, 1e-3))
    return lim.reshape(-1, 1)


def _inputs_lyapunov(rng):
    return list(_point(rng))


def _inputs_stage(rng):
    return stage_inputs(lambda r: list(_point(r)))(rng)


INPUTS = {"nested_integral": _inputs_controller, "nested_integral_lyapunov": _inputs_lyapunov,
          "stage_nested_integral": _inputs_stage}


@pytest.mark.parametrize("name", sorted(INPUTS))
def test_parity_c_vs_sympy(lib, specs, rng_factory, name):
    """|C - SymPy| <= PARITY_RTOL * max(|SymPy|, rounding scale) at every point."""
    spec = specs[name]
    args = INPUTS[name](rng_factory(200 + sorted(INPUTS).index(name)))
    assert_parity_with_sympy(lib, spec, name, args)


def test_the_limit_samples_clip_about_half_of_the_limited_points(lib):
    xa, ref, plant, g, umax = _inputs_controller(np.random.default_rng(3))
    out, _ = lib.batch("nested_integral", xa, ref, plant, g, umax)
    lim = np.isfinite(umax[:, 0])
    clipped = lim & (np.abs(out[:, 1]) == umax[:, 0])
    assert 0.3 < clipped.sum() / lim.sum() < 0.7
    assert np.all(out[clipped, 0] == 0.0)  # anti-windup: z' = 0 while clipped
