"""Bezier reference: transitions over decades of duration (T = t_f - t_i from 1/70 to 4.5
times the plant's default one: 0.1 s to 31 s for the beam), times on [t_i - T/2,
t_f + T/2], a tenth at the knots t_i, t_f and within 1e-6 T of them."""

from maglev_sym.references import REFERENCES
from parity.draws import signed


def refine(ctx):
    p, t = ctx.args["bezier"], ctx.args["t"]
    n, rng = len(p), ctx.rng
    _, _, ti0, tf0 = ctx.plant.default_reference(REFERENCES["bezier"])
    T = (tf0 - ti0) * 10.0 ** rng.uniform(-1.85, 0.65, n)
    p[:, 3] = p[:, 2] + T
    tau = rng.uniform(-0.5, 1.5, n)
    k = n // 10
    tau[:k] = rng.choice([0.0, 1.0], k) + signed(rng, k, 0, 1e-6)
    t[:, 0] = p[:, 2] + T * tau
    t[k:k + 200, 0] = p[k:k + 200, 2]
    t[k + 200:k + 400, 0] = p[k + 200:k + 400, 3]
