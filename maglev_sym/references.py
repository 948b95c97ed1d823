"""Reference trajectories for the beam angle, symbolic, with derivatives up to the third.

Both references are functions of time and of a runtime parameter vector (the
fields of :class:`~maglev_sym.parameters.BezierReference` or
:class:`~maglev_sym.parameters.SineReference`), so the generated C takes them as
inputs instead of baking them in.
"""

from __future__ import annotations

import sympy as sp

from .model import t

__all__ = ["BEZIER_SYMBOLS", "SINE_SYMBOLS", "bezier_psi", "bezier", "sine", "N_DERIVATIVES"]

#: the controllers need x1*, x1*', x1*'', x1*'''
N_DERIVATIVES = 4

x_i, x_f, t_i, t_f = sp.symbols("x_i x_f t_i t_f", real=True)
BEZIER_SYMBOLS = (x_i, x_f, t_i, t_f)
c_off, a_amp, w_freq = sp.symbols("c a w", real=True)
SINE_SYMBOLS = (c_off, a_amp, w_freq)

_tau = sp.Symbol("tau", real=True)


def bezier_psi(tau: sp.Expr = _tau) -> sp.Expr:
    """psi(tau) = tau^5 (126 - 420 tau + 540 tau^2 - 315 tau^3 + 70 tau^4)."""
    return tau**5 * (126 - 420 * tau + 540 * tau**2 - 315 * tau**3 + 70 * tau**4)


def bezier() -> list[sp.Expr]:
    """Rest-to-rest reference and its first three time derivatives.

    tau = (t - t_i)/(t_f - t_i) is clipped to [0, 1].  Because psi^(k)(0) =
    psi^(k)(1) = 0 for k = 1..4, evaluating the derivatives of psi at the clipped
    tau gives the exact derivatives of the clipped reference for every t (zero
    outside the transition), without any piecewise definition.
    """
    T = t_f - t_i
    tau_clipped = sp.Min(sp.Max((t - t_i) / T, 0), 1)
    psi = bezier_psi(_tau)
    out = []
    for k in range(N_DERIVATIVES):
        dpsi = sp.diff(psi, _tau, k)
        out.append((x_i if k == 0 else 0) + (x_f - x_i) * dpsi.subs(_tau, tau_clipped) / T**k)
    return out


def sine() -> list[sp.Expr]:
    """x1*(t) = c + a sin(w t) and its first three time derivatives."""
    ref = c_off + a_amp * sp.sin(w_freq * t)
    return [sp.diff(ref, t, k) for k in range(N_DERIVATIVES)]
