"""Super-twisting: sigma of either sign over four decades, |sigma| in [1e-3, 10] (kept off
sigma = 0, where sign() switches: tests/tolerances.py), the integral z ~ N(0, k2^2)."""


def refine(ctx):
    g = ctx.args["super_twisting"][ctx.rows]
    lam1, lam2 = g[:, 2], g[:, 3]
    n, rng = len(g), ctx.rng
    e = ctx.errors()
    sigma = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-3, 1, n)
    e[:, 2] = sigma - lam2 * e[:, 1] - lam1 * e[:, 0]
    ctx.set_errors(e)
    ctx.args[ctx.state_key][ctx.rows, -1] = rng.normal(0, 1.0, n) * g[:, 1]
