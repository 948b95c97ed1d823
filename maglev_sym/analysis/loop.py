"""The closed loop of a registered controller and plant, linearised at an equilibrium and
broken at the plant input u.

The loop's pieces are the Jacobians of the derivation itself, taken symbolically (SymPy)
at the operating point, not finite differences:

* the plant, dx' = A dx + B du, from ``plant.vector_field()``;
* the controller's law u_c = u(x, z, r) (``Controller.derive``): du_c = K_x dx + K_z dz;
* a stateful controller's z' = g(x, z, u_applied, r) (``Controller.dynamics``, called with
  the law's unclipped input, the applied input as the symbol ``u_applied`` and no limit,
  u_max = +inf): dz' = G_x dx + G_z dz + G_u du.

The reference is held at rest at the operating point y (r = (y, 0, 0, 0)); the state is
the plant's equilibrium there (x2 = 0, the current that holds it, from the flat inverse)
and z the controller state whose law gives the equilibrium input (z = 0 for every
registered controller with the exact model).  The controller uses the plant's own
parameters (no model error) and measures the full state (the firmware's observer is not in
this loop; its one sample of delay is simulated, :mod:`.margins`).

Non-smooth operations are resolved at the point before differentiating: a saturation
(``Min``/``Max``) by its active argument (at these equilibria every saturation of the
laws is in its linear region, so the linearisation is the unsaturated law's), a
``Piecewise`` (the anti-windup of the integral laws) by the branch whose condition holds,
``Abs`` and ``sign`` by their sign.  Where one of them sits exactly on its corner at the
point (the ``sign(sigma)`` of the sliding law (33), the ``|sigma|^(1/2) sign(sigma)`` of the
super-twisting law at sigma = 0) the law has no linearisation and
:class:`NotLinearisableError` says which operation and why.

Sign convention: the loop is cut at the plant input; an input w injected there returns as
the controller's output u_c, and L(s) is the return ratio, L(s) = -(u_c / w)(s), so the
closed loop (w = u_c) has the characteristic polynomial of 1 + L(s).  With G_u = 0 (every
registered controller) L = K(s) P(s), P(s) = (sI - A)^-1 B and K(s) = -(K_x + K_z (sI -
G_z)^-1 G_x): negative feedback, the textbook form; an LQR u = -K dx gives L = K (sI -
A)^-1 B.  In general (:attr:`Loop.open_loop`) the cut loop has the state (dx, dz) and
L = C_L (sI - A_L)^-1 B_L.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import mpmath
import numpy as np
import sympy as sp

from ..controllers import REF, get_controller
from ..plants import get_plant
from ..references import get_reference
from ..symbolic.flatness import derive

__all__ = ["Loop", "NotLinearisableError", "OperatingPoint", "operating_points", "linearise",
           "U_APPLIED", "DIGITS"]

#: working precision of the operating point and the Jacobians, decimal digits: an error
#: that is zero at the equilibrium evaluates to ~1e-48, far from any corner of the law
DIGITS = 50
#: |argument| below which a non-smooth operation counts as on its corner (at 50 digits)
_CORNER = sp.Float(1e-30)
#: the applied input a controller state's z' may read (the loop's input w)
U_APPLIED = sp.Symbol("u_applied", real=True)


class NotLinearisableError(ValueError):
    """The law is not differentiable at the operating point (a switch or a corner).

    Attributes
    ----------
    short : str
        One line for a table: the operation and why (``"sign(s) switches at s = 0"``).
    """

    def __init__(self, short: str, argument: sp.Expr):
        text = str(argument)
        text = text if len(text) <= 120 else text[:117] + "..."
        super().__init__(f"{short}, at the operating point; s = {text}")
        self.short = short


@dataclass(frozen=True)
class OperatingPoint:
    """An equilibrium: the flat output held at rest at ``y``; ``label`` names it."""

    label: str
    y: float


def operating_points(plant=None) -> tuple[OperatingPoint, ...]:
    """The equilibria at the centre of the plant's default sine and at its two extremes.

    Beam balance 0.4 rad and 0.4 -+ 0.1 rad; levitated ball 6 mm and 6 -+ 1 mm.
    """
    c, a, _ = get_plant(plant).default_reference(get_reference("sine"))
    return (OperatingPoint("centre", float(c)), OperatingPoint("low", float(c - a)),
            OperatingPoint("high", float(c + a)))


@dataclass(frozen=True)
class Loop:
    """The loop of one controller on one plant, linearised at one operating point.

    Attributes
    ----------
    A, B : ndarray
        The plant's Jacobians (n x n, n x 1).
    Kx, Kz : ndarray
        du_c/dx (1 x n) and du_c/dz (1 x m).
    Gx, Gz, Gu : ndarray
        dz'/dx (m x n), dz'/dz (m x m), dz'/du_applied (m x 1); m = 0 for a static law.
    x, z : tuple of float
        The equilibrium state and controller state.
    u : float
        The equilibrium input, V.
    poles : tuple of complex
        The closed loop's poles, from its Jacobian at :data:`DIGITS` digits.
    """

    controller: str
    plant: str
    point: OperatingPoint
    A: np.ndarray
    B: np.ndarray
    Kx: np.ndarray
    Kz: np.ndarray
    Gx: np.ndarray
    Gz: np.ndarray
    Gu: np.ndarray
    x: tuple
    z: tuple
    u: float
    poles: tuple = ()

    @property
    def open_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_L, B_L, C_L): the loop cut at the plant input, state (dx, dz), L = C_L (sI -
        A_L)^-1 B_L (the return ratio, C_L = -(K_x, K_z))."""
        n, m = self.A.shape[0], self.Gz.shape[0]
        AL = np.zeros((n + m, n + m))
        AL[:n, :n] = self.A
        AL[n:, :n], AL[n:, n:] = self.Gx, self.Gz
        BL = np.vstack([self.B, self.Gu])
        CL = -np.hstack([self.Kx, self.Kz])
        return AL, BL, CL

    def closed_loop(self, gain: float = 1.0) -> np.ndarray:
        """A_L - gain B_L C_L: the Jacobian of the closed loop with the loop gain scaled by
        ``gain`` (1: the loop as designed)."""
        AL, BL, CL = self.open_loop
        return AL - gain * BL @ CL

    def L(self, w) -> np.ndarray:
        """L(jw) at the frequencies ``w`` [rad/s] (array)."""
        return _response(*self.open_loop, w)

    def S(self, w) -> np.ndarray:
        """The sensitivity 1 / (1 + L(jw)), from the closed loop: 1 - C_L (jw - A_cl)^-1 B_L
        (finite at w = 0 and at poles of L on the imaginary axis)."""
        _, BL, CL = self.open_loop
        return 1.0 - _response(self.closed_loop(), BL, CL, w)

    def noise_to_input(self, w) -> np.ndarray:
        """(u / n)(jw): from a noise n added to the measured flat output x1 to the plant's
        input u, in the closed loop [V per unit of x1]."""
        n = self.A.shape[0]
        AL, BL, CL = self.open_loop
        e1 = np.zeros((n + self.Gz.shape[0], 1))
        e1[0, 0] = 1.0
        Bn = BL @ (-CL @ e1)  # the noise enters u_c as K_x e1 n, and z' through G_x e1 n
        Bn[n:, :] += self.Gx[:, :1]
        return _response(self.closed_loop(), Bn, -CL, w) + self.Kx[0, 0]


def _response(A, B, C, w) -> np.ndarray:
    """C (jw - A)^-1 B at the frequencies ``w`` (complex inf where jw is an eigenvalue)."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    M = 1j * w[:, None, None] * np.eye(A.shape[0]) - A
    try:
        return (C @ np.linalg.solve(M, np.broadcast_to(B, (len(w),) + B.shape)))[:, 0, 0]
    except np.linalg.LinAlgError:  # one frequency on a pole: that one is inf
        out = np.empty(len(w), dtype=complex)
        for i, Mi in enumerate(M):
            try:
                out[i] = (C @ np.linalg.solve(Mi, B))[0, 0]
            except np.linalg.LinAlgError:
                out[i] = complex(math.inf, 0.0)
        return out


# ---------------------------------------------------------------- the point
def _value(expr: sp.Expr, at: dict) -> sp.Float:
    v = sp.N(expr.xreplace(at), DIGITS)
    if not v.is_real:
        raise ValueError(f"{expr} is not real at the operating point: {v}")
    return v


def _smooth(expr, at: dict):
    """``expr`` with every Min/Max, Piecewise, Abs and sign replaced by its branch active
    at the point ``at`` (NotLinearisableError where one is on its corner)."""
    if not isinstance(expr, sp.Basic) or expr.is_Atom:
        return expr
    if isinstance(expr, sp.Piecewise):
        for e, cond in expr.args:
            if bool(cond.xreplace(at)):
                return _smooth(e, at)
        raise ValueError(f"no branch of {expr} holds at the operating point")
    args = [_smooth(a, at) for a in expr.args]
    if isinstance(expr, (sp.Min, sp.Max)):
        vals = [_value(a, at) for a in args]
        best = max(vals) if isinstance(expr, sp.Max) else min(vals)
        active = [a for a, v in zip(args, vals) if abs(v - best) <= _CORNER * (1 + abs(best))]
        if len(active) > 1:
            raise NotLinearisableError(f"{type(expr).__name__} has a corner (a saturation at "
                                       "its level)", expr)
        return active[0]
    if isinstance(expr, (sp.Abs, sp.sign)):
        v = _value(args[0], at)
        if abs(v) <= _CORNER:
            what = "sign(s) switches" if isinstance(expr, sp.sign) else "abs(s) has a corner"
            raise NotLinearisableError(f"{what} at s = 0", args[0])
        s = 1 if v > 0 else -1
        return args[0] * s if isinstance(expr, sp.Abs) else sp.Integer(s)
    return expr.func(*args)


@cache
def _symbolic(controller, plant):
    """The law, z' and the plant's field of ``controller`` on ``plant`` (SymPy)."""
    d = derive(plant)
    law = controller.derive(d)
    zdot = list(controller.dynamics(d, law, U_APPLIED, sp.oo)) if controller.states else []
    return law, zdot, plant.vector_field()


def _equilibrium(plant, y):
    """(x, u) at rest at y, at :data:`DIGITS` digits, on the plant's declared parameters."""
    d = derive(plant)
    pars = {s: sp.Float(v, DIGITS) for s, v in zip(plant.params.symbols, plant.params.defaults)}
    F = {d.FLAT[0]: sp.Float(y, DIGITS), **{f: sp.Integer(0) for f in d.FLAT[1:]}}
    x = [_value(e.xreplace(F), pars) for e in d.flat_inverse(1)]
    X = plant.state_symbols
    u = sp.solve(plant.vector_field()[-1], plant.u)[0]
    return x, _value(u, {**pars, **dict(zip(X, x))}), pars


def _controller_state(controller, law, at: dict) -> list:
    """z at which the law gives the equilibrium input (the root nearest 0, mpmath)."""
    Z = controller.state_symbols
    if not Z:
        return []
    if len(Z) != 1:
        raise ValueError(f"controller {controller.name!r}: only one controller state is "
                         f"supported here, it has {len(Z)}")
    fn = sp.lambdify(Z[0], law.u.xreplace(at) - at[U_APPLIED], modules="mpmath")
    with mpmath.workdps(DIGITS):
        return [sp.Float(mpmath.findroot(fn, mpmath.mpf(0)), DIGITS)]


def _matrix(exprs, syms, at) -> mpmath.matrix:
    """The Jacobian d exprs / d syms at ``at``, at :data:`DIGITS` digits."""
    J = sp.Matrix(exprs).jacobian(sp.Matrix(syms)) if exprs and syms else sp.zeros(
        len(exprs), len(syms))
    with mpmath.workdps(DIGITS):
        out = mpmath.matrix(len(exprs), len(syms)) if exprs and syms else None
        for i in range(J.rows if out is not None else 0):
            for j in range(J.cols):
                out[i, j] = mpmath.mpf(str(_value(J[i, j], at)))
    return out


def _array(M, shape) -> np.ndarray:
    return np.zeros(shape) if M is None else np.array(M.tolist(), dtype=float).reshape(shape)


def _poles(J: dict, n: int, m: int) -> tuple[complex, ...]:
    """Eigenvalues of the closed-loop Jacobian at :data:`DIGITS` digits (a repeated pole
    splits by ~1e-12 relative instead of ~1e-4 in double)."""
    with mpmath.workdps(DIGITS):
        Acl = mpmath.matrix(n + m, n + m)
        for i in range(n):
            for j in range(n):
                Acl[i, j] = J["A"][i, j] + J["B"][i, 0] * J["Kx"][0, j]
            for j in range(m):
                Acl[i, n + j] = J["B"][i, 0] * J["Kz"][0, j]
        for i in range(m):
            for j in range(n):
                Acl[n + i, j] = J["Gx"][i, j] + J["Gu"][i, 0] * J["Kx"][0, j]
            for j in range(m):
                Acl[n + i, n + j] = J["Gz"][i, j] + J["Gu"][i, 0] * J["Kz"][0, j]
        ev = mpmath.eig(Acl, left=False, right=False)
    return tuple(sorted((complex(e) for e in ev), key=lambda c: (c.real, c.imag)))


def linearise(controller, plant=None, point: OperatingPoint | float | None = None,
              gains=None) -> Loop:
    """The loop of ``controller`` on ``plant`` linearised at ``point``.

    Parameters
    ----------
    controller : str or Controller
        A registered controller.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    point : OperatingPoint or float, optional
        The flat output of the equilibrium (default: the centre of the plant's sine).
    gains : the controller's gain dataclass, optional
        Default: the controller's defaults for ``plant``.

    Returns
    -------
    Loop

    Raises
    ------
    NotLinearisableError
        If the law switches or has a corner at the point (named).
    ValueError
        If the point is no equilibrium of the closed loop (the residual is named).
    """
    c, pl = get_controller(controller), get_plant(plant)
    if point is None:
        point = operating_points(pl)[0]
    if not isinstance(point, OperatingPoint):
        point = OperatingPoint(f"y = {float(point):g}", float(point))
    law, zdot, f = _symbolic(c, pl)
    g = c.gains_for(pl) if gains is None else gains
    x, u_eq, at = _equilibrium(pl, point.y)
    at.update({s: sp.Float(float(getattr(g, n)), DIGITS) for s, n in
               zip(c.gains.symbols, c.gains.names)})
    at.update(dict(zip(REF, [sp.Float(point.y, DIGITS)] + [sp.Integer(0)] * 3)))
    X = pl.state_symbols
    at.update(dict(zip(X, x)))
    at[U_APPLIED] = u_eq
    z = _controller_state(c, law, at)
    Z = c.state_symbols
    at.update(dict(zip(Z, z)))
    u_c = _smooth(law.u, at)
    zd = [_smooth(e, at) for e in zdot]
    at_u = {**at, pl.u: u_eq}
    res = [float(abs(_value(e, at_u))) for e in list(f) + zd] + [float(abs(_value(u_c, at)
                                                                           - u_eq))]
    scale = 1e-20 * (1 + float(abs(u_eq)))
    if max(res) > scale:
        raise ValueError(f"{c.name} on {pl.name} at y = {point.y:g}: not an equilibrium of "
                         f"the closed loop (largest residual {max(res):.3g})")
    n, m = len(X), len(Z)
    J = {"A": _matrix(list(f), X, at_u), "B": _matrix(list(f), [pl.u], at_u),
         "Kx": _matrix([u_c], X, at), "Kz": _matrix([u_c], Z, at), "Gx": _matrix(zd, X, at),
         "Gz": _matrix(zd, Z, at), "Gu": _matrix(zd, [U_APPLIED], at)}
    shapes = {"A": (n, n), "B": (n, 1), "Kx": (1, n), "Kz": (1, m), "Gx": (m, n),
              "Gz": (m, m), "Gu": (m, 1)}
    return Loop(c.name, pl.name, point, **{k: _array(J[k], shapes[k]) for k in J},
                x=tuple(float(v) for v in x), z=tuple(float(v) for v in z), u=float(u_eq),
                poles=_poles(J, n, m))
