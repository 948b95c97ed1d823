"""Nested saturation with integral action: y = T4 (z/w-scaled integral, e) near the
saturation corners |y1| ~ gamma, |y2 + s1| ~ beta, |y3 + s2| ~ alpha K (both sides)."""

import numpy as np

T4 = np.array([[1.0, 3, 3, 1], [0, 1, 2, 1], [0, 0, 1, 1], [0, 0, 0, 1]])


def refine(ctx):
    g = ctx.args["nested_integral"][ctx.rows]
    K, alpha, beta, gamma, w = g.T
    n, rng = len(g), ctx.rng
    y = rng.uniform(-5, 5, (n, 4)) * 10.0 ** rng.uniform(-3, 1, (n, 1))
    sgn = rng.choice([-1.0, 1.0], (n, 3))
    near = 1 + rng.uniform(-1e-3, 1e-3, (n, 3))
    y[:, 0] = sgn[:, 0] * gamma * near[:, 0]
    s1 = np.clip(y[:, 0], -gamma, gamma)
    y[:, 1] = sgn[:, 1] * beta * near[:, 1] - s1
    s2 = np.clip(y[:, 1] + s1, -beta, beta)
    y[:, 2] = sgn[:, 2] * (alpha * K) * near[:, 2] - s2
    zeta = np.linalg.solve(T4, y.T).T
    ctx.set_errors(zeta[:, 1:] * np.column_stack([np.ones(n), w, w**2]))
    ctx.args[ctx.state_key][ctx.rows, -1] = zeta[:, 0] / w
