"""Boundary-layer sliding mode: sigma / phi uniform in [-3, 3] (both sides of the layer), a
quarter within 1e-6..1e-3 (relative) of the layer's edges |sigma| = phi."""

from parity.draws import signed


def refine(ctx):
    g = ctx.args["sliding_bl"][ctx.rows]
    phi, lam1, lam2 = g[:, 1], g[:, 2], g[:, 3]
    n, rng = len(g), ctx.rng
    s = rng.uniform(-3, 3, n)
    k = n // 4
    s[:k] = rng.choice([-1.0, 1.0], k) * (1 + signed(rng, k, 1e-6, 1e-3))
    e = ctx.errors()
    e[:, 2] = s * phi - lam2 * e[:, 1] - lam1 * e[:, 0]
    ctx.set_errors(e)
