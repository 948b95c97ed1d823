"""Lyapunov decrease of docs/NESTED_INTEGRAL.md, evaluated through the compiled C
(``maglev_nested_integral_lyapunov``).

The C returns y = T4 (omega z, e1, e2/omega, e3/omega^2), V_i = y_i^2 / 2, V = |y|^2 / 2
and their real-time derivatives along the *true* closed loop (plant (1) with the
controller's input, z' = e1), computed by the chain rule through the plant's vector
field -- the C never sees the integrator chain.  The test computes what the proof says
these derivatives are from the chain algebra alone (numpy, written here), with
s1 = sat_gamma(y1), s2 = sat_beta(y2 + s1), s3 = K sat_alpha((y3 + s2) / K):

    V4' = omega y4 (-y4 - s3),  V3' = -omega y3 s3,
    V2' = omega y2 (y3 - s3),   V1' = omega y1 (y2 + y3 - s3),

and checks the signs the proof uses, in the region where each is claimed:
(a) V4' < 0 for |y4| > alpha K; (b) V3' < 0 for |y3| > beta (any state);
(c) V2' < 0 for |y2| > gamma once the outer saturation is off; (d) V1' < 0 once the
outer and middle are off; (e) V' = -omega y^T M y, M = (I + J) / 2 > 0, with none active.
Points are built in each region: y (and the gains) drawn, z and e from y, the
reference r = F(x) - e.
"""

from __future__ import annotations

import numpy as np
import pytest
from sampling import PAPER_PLANT, flat_F, plants, states

from maglev_sym.runtime.bindings import load_library

NAME = "nested_integral_lyapunov"
T4 = np.array([[1.0, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]])
M = (np.eye(4) + np.ones((4, 4))) / 2
N = 400


@pytest.fixture(scope="module")
def lib():
    return load_library()


def _gains(rng, n):
    """(K, alpha, beta, gamma, omega) with alpha K > 2 beta, beta > 2 gamma (margins)."""
    K = rng.uniform(0.2, 5.0, n)
    gamma = rng.uniform(0.05, 2.0, n)
    beta = 2 * gamma * rng.uniform(1.01, 3.0, n)
    alpha = 2 * beta / K * rng.uniform(1.01, 3.0, n)
    return np.column_stack([K, alpha, beta, gamma, rng.uniform(0.5, 8.0, n)])


def _sat(s, m):
    return np.clip(s, -m, m)


def _evaluate(lib, rng, y, gains):
    """The C's outputs at points whose Teel coordinates are y (n, 4)."""
    n = len(y)
    x = states(rng, n)
    plant = plants(rng, n)
    w = gains[:, 4]
    zeta = np.linalg.solve(T4, y.T).T
    z = zeta[:, 0] / w
    e = zeta[:, 1:] * np.column_stack([np.ones(n), w, w**2])
    ref = np.column_stack([flat_F(x, plant) - e, rng.uniform(-20, 20, n)])
    out, status = lib.batch(NAME, np.column_stack([x, z]), ref, plant, gains)
    assert not status.any()
    return out


def _expected(y, gains):
    K, alpha, beta, gamma, w = gains.T
    s1 = _sat(y[:, 0], gamma)
    s2 = _sat(y[:, 1] + s1, beta)
    s3 = K * _sat((y[:, 2] + s2) / K, alpha)
    return np.column_stack([w * y[:, 0] * (y[:, 1] + y[:, 2] - s3), w * y[:, 1] * (y[:, 2] - s3),
                            -w * y[:, 2] * s3, w * y[:, 3] * (-y[:, 3] - s3)])


def _close(c, expect, y, gains):
    # the C goes through h and p of the plant: rounding of order eps times their size
    scale = gains[:, 4:5] * (1.0 + np.abs(y).sum(axis=1, keepdims=True)) ** 2 * 1e3
    assert np.all(np.abs(c - expect) <= 1e-9 * scale), np.max(np.abs(c - expect) / scale)


def test_outputs_are_the_coordinates_and_the_chain_derivatives(lib):
    rng = np.random.default_rng(1)
    g = _gains(rng, N)
    y = rng.normal(0, 3, (N, 4)) * g[:, 2:3]
    out = _evaluate(lib, rng, y, g)
    np.testing.assert_allclose(out[:, :4], y, rtol=1e-9, atol=1e-9 * np.abs(y).max())
    np.testing.assert_allclose(out[:, 4:8], y**2 / 2, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(out[:, 8], (y**2).sum(axis=1) / 2, rtol=1e-8)
    _close(out[:, 9:13], _expected(y, g), y, g)
    np.testing.assert_allclose(out[:, 13], out[:, 9:13].sum(axis=1), rtol=1e-9, atol=1e-9)


def test_a_V4_decreases_outside_alpha_K(lib):
    rng = np.random.default_rng(2)
    g = _gains(rng, N)
    y = rng.normal(0, 5, (N, 4)) * g[:, 2:3]
    y[:, 3] = rng.choice([-1, 1], N) * g[:, 0] * g[:, 1] * rng.uniform(1.01, 5, N)
    assert np.all(_evaluate(lib, rng, y, g)[:, 12] < 0)


def test_b_V3_decreases_outside_beta_from_any_state(lib):
    rng = np.random.default_rng(3)
    g = _gains(rng, N)
    y = rng.normal(0, 5, (N, 4)) * g[:, 2:3]
    y[:, 2] = rng.choice([-1, 1], N) * g[:, 2] * rng.uniform(1.01, 8, N)
    assert np.all(_evaluate(lib, rng, y, g)[:, 11] < 0)


def test_c_V2_decreases_outside_gamma_once_the_outer_saturation_is_off(lib):
    rng = np.random.default_rng(4)
    g = _gains(rng, N)
    y = rng.normal(0, 5, (N, 4)) * g[:, 2:3]
    y[:, 2] = rng.uniform(-1, 1, N) * (g[:, 0] * g[:, 1] - g[:, 2])  # |y3 + s2| <= alpha K
    y[:, 1] = rng.choice([-1, 1], N) * g[:, 3] * rng.uniform(1.01, 8, N)
    assert np.all(_evaluate(lib, rng, y, g)[:, 10] < 0)


def test_d_V1_decreases_once_the_outer_and_middle_saturations_are_off(lib):
    rng = np.random.default_rng(5)
    g = _gains(rng, N)
    y = rng.normal(0, 5, (N, 4)) * g[:, 2:3]
    y[:, 2] = rng.uniform(-1, 1, N) * (g[:, 0] * g[:, 1] - g[:, 2])
    y[:, 1] = rng.uniform(-1, 1, N) * (g[:, 2] - g[:, 3])  # |y2 + s1| <= beta
    y[:, 0] = rng.choice([-1, 1], N) * g[:, 3] * rng.uniform(0.01, 8, N)
    assert np.all(_evaluate(lib, rng, y, g)[:, 9] < 0)


def test_e_V_decreases_like_minus_omega_yMy_when_no_saturation_is_active(lib):
    rng = np.random.default_rng(6)
    g = _gains(rng, N)
    y = np.zeros((N, 4))
    y[:, 0] = rng.uniform(-1, 1, N) * g[:, 3]
    y[:, 1] = rng.uniform(-1, 1, N) * (g[:, 2] - g[:, 3])
    y[:, 2] = rng.uniform(-1, 1, N) * (g[:, 0] * g[:, 1] - g[:, 2])
    y[:, 3] = rng.normal(0, 3, N) * g[:, 2]
    out = _evaluate(lib, rng, y, g)
    expect = -g[:, 4] * np.einsum("ni,ij,nj->n", y, M, y)
    _close(out[:, 13:14], expect[:, None], y, g)
    assert np.all(out[:, 13] < 0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_the_default_plant_point_is_admissible(lib):
    # the paper's plant itself (not only the random ones)
    rng = np.random.default_rng(7)
    g = _gains(rng, 1)
    y = np.array([[0.1, -0.2, 0.3, 0.4]]) * g[0, 3]
    x = np.array([0.4, 0.0, 5.4655])
    w = g[0, 4]
    zeta = np.linalg.solve(T4, y[0])
    e = zeta[1:] * np.array([1, w, w**2])
    ref = np.concatenate([flat_F(x[None], PAPER_PLANT[None])[0] - e, [1.0]])
    out = lib.call(NAME, np.concatenate([x, [zeta[0] / w]]), ref, PAPER_PLANT, g[0])
    _close(out[None, 9:13], _expected(y, g), y, g)
