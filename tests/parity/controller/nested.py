"""Nested saturation: errors at the corners of the saturations of (16), |q1| ~ beta and
|q2 + sat(q1)| ~ alpha K, on both sides (the scaled coordinates q = T diag(1, 1/w, 1/w^2) e).
The boundary alpha K = 2 beta is in the generic sample (the declared constraint's)."""

from sampling import corner_q, e_from_q


def refine(ctx):
    g = ctx.args["nested"][ctx.rows]
    ctx.set_errors(e_from_q(corner_q(ctx.rng, len(g), g), g[:, 3]))
