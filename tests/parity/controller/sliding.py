"""Sliding mode (33): sigma = e3 + lambda2 e2 + lambda1 e1 tiny but nonzero,
|sigma| >= 1e-7 (1 + lambda1 + lambda2), at least 10^6 times its rounding error, so that
sign(sigma) is decided alike in C and in NumPy."""

from parity.draws import signed


def refine(ctx):
    g = ctx.args["sliding"][ctx.rows]
    lam1, lam2 = g[:, 1], g[:, 2]
    e = ctx.errors()
    sigma = signed(ctx.rng, len(g), 1e-7, 1e-5) * (1 + lam1 + lam2)
    e[:, 2] = sigma - lam2 * e[:, 1] - lam1 * e[:, 0]
    ctx.set_errors(e)
