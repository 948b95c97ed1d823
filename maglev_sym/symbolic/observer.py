"""The observer of the states a rig does not measure, derived from the plant's declarations.

A plant declares which states it measures (``Plant.measured``; both plants here: the
flat output x1 and the current x3).  The *observed chain* is the unmeasured states plus
the measured states whose derivative depends on them (here x1, since x1' = x2).  If the
chain's vector field is affine in the unmeasured states with a constant coefficient,

    x_c' = A x_c + phi(y),        A constant, phi a function of the measurements only,

then the observer ``x^' = A x^ + phi(y) + L (C x_c - C x^)`` has the *exactly linear*
error dynamics ``e' = (A - L C) e``: the nonlinearity of the plant (the magnetic force)
enters through the measured states only and cancels.  That is why this observer, and not
a high-gain observer of the whole flat chain (which differentiates the noisy
measurements twice) or an extended Kalman filter (a Riccati update per sample, and
covariances the user must tune), is the choice here: it costs a few multiply-adds per
sample, its convergence is a property of two constant matrices, and it is proved below.

Discretisation (what the firmware runs, once per sample period Ts): phi is interpolated
linearly between the samples (first-order hold, exact for a phi that is linear in t):

    x-[k] = Ad x^[k-1] + B0 phi[k-1] + B1 phi[k],    x^[k] = x-[k] + L (y_c[k] - C x-[k]),

with ``Ad = exp(A Ts)``, ``B0 = int_0^Ts exp(A (Ts - s)) (1 - s/Ts) ds`` and ``B1`` the same
with ``s/Ts``.  The error obeys ``e[k] = (I - L C) Ad e[k-1] + (I - L C) d[k]``, ``d[k]`` the
interpolation error of phi (O(Ts^3 phi'')).  ``L`` is Ackermann's gain of this *current*
estimator: every eigenvalue of ``(I - L C) Ad`` is ``lambda = exp(-omega_o Ts)``
(``omega_o`` the observer bandwidth), checked here symbolically on the characteristic
polynomial, so the error decays as ``lambda^k`` for every plant parameter and sample period.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

__all__ = ["TS", "OMEGA_O", "LAMBDA", "Observer", "derive_observer"]

#: the sample period and the observer bandwidth (rad/s), symbols of the discrete matrices
TS = sp.Symbol("T_s", positive=True)
OMEGA_O = sp.Symbol("omega_o", positive=True)
#: the repeated eigenvalue of the error dynamics, lambda = exp(-omega_o Ts) in (0, 1): the
#: gain L is a polynomial in it (the C computes it once, in init)
LAMBDA = sp.Symbol("lambda_o", positive=True)


@dataclass(frozen=True)
class Observer:
    """The derived observer of one plant.

    ``chain``: the observed states' indices (in state order); ``measured_chain``: the
    position in ``chain`` of its one measured state (the output ``C``); ``measured``: the
    indices of every measured state (the firmware's measurement vector, in state order);
    ``A`` (constant), ``phi`` (a function of the measured states), ``Ad``, ``B0``, ``B1``
    (functions of the parameters and :data:`TS`) and ``L`` (of :data:`TS` and
    :data:`LAMBDA`); ``lam`` is LAMBDA's value exp(-omega_o Ts).
    """

    chain: tuple[int, ...]
    measured_chain: int
    measured: tuple[int, ...]
    A: sp.Matrix
    phi: sp.Matrix
    Ad: sp.Matrix
    B0: sp.Matrix
    B1: sp.Matrix
    L: sp.Matrix
    lam: sp.Expr

    @property
    def n(self) -> int:
        """The size of the observed chain."""
        return len(self.chain)

    def error_matrix(self) -> sp.Matrix:
        """``(I - L C) Ad``: the discrete error dynamics e[k] = M e[k-1]."""
        C = sp.zeros(1, self.n)
        C[0, self.measured_chain] = 1
        return (sp.eye(self.n) - self.L * C) * self.Ad

    def gain(self) -> sp.Matrix:
        """L as a function of the parameters, :data:`TS` and :data:`OMEGA_O`."""
        return self.L.subs(LAMBDA, self.lam)


def _chain(plant, measured, f) -> tuple[tuple[int, ...], sp.Matrix, sp.Matrix]:
    """(the chain's indices, A, phi), or ValueError where the structure does not hold."""
    xs = plant.state_symbols
    hidden = [i for i in range(plant.n) if i not in measured]
    hs = [xs[i] for i in hidden]
    chain = tuple(sorted(set(hidden) | {i for i in measured if f[i].has(*hs)}))
    params = set(plant.params.symbols)
    A = sp.zeros(len(chain), len(chain))
    phi = sp.zeros(len(chain), 1)
    for r, i in enumerate(chain):
        rest = f[i]
        for j in hidden:
            coeff = sp.simplify(sp.diff(f[i], xs[j]))
            if not coeff.free_symbols <= params:
                raise ValueError(f"{plant.name}: x{i + 1}' is not affine in the unmeasured "
                                 f"x{j + 1} with a constant coefficient ({coeff}): no "
                                 "observer with linear error dynamics")
            A[r, chain.index(j)] = coeff
            rest = rest - coeff * xs[j]
        rest = sp.expand(rest)
        if rest.has(*hs) or rest.has(plant.u):
            raise ValueError(f"{plant.name}: x{i + 1}' depends on the unmeasured states or "
                             f"the input outside its affine part: {rest}")
        phi[r] = rest
    return chain, A, phi


def _hold_matrices(A: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(Ad, B0, B1) of the first-order hold over TS (module docstring)."""
    s = sp.Symbol("s", nonnegative=True)
    Ad = sp.simplify((A * TS).exp())
    E = (A * (TS - s)).exp()
    B0 = (E * (1 - s / TS)).applyfunc(lambda e: sp.simplify(sp.integrate(e, (s, 0, TS))))
    B1 = (E * (s / TS)).applyfunc(lambda e: sp.simplify(sp.integrate(e, (s, 0, TS))))
    return Ad, B0, B1


def _current_estimator_gain(Ad: sp.Matrix, c: int, lam: sp.Expr) -> sp.Matrix:
    """Ackermann's gain L placing every eigenvalue of (I - L C) Ad at ``lam``."""
    n = Ad.shape[0]
    C = sp.zeros(1, n)
    C[0, c] = 1
    O = sp.Matrix.vstack(*[C * Ad ** (k + 1) for k in range(n)])
    if sp.simplify(O.det()) == 0:
        raise ValueError("the observed chain is not observable from its measured state")
    alpha = sp.zeros(n, n)
    for k, a in enumerate(sp.Poly((sp.Symbol("z") - lam) ** n, sp.Symbol("z")).all_coeffs()):
        alpha += a * Ad ** (n - k)
    e_n = sp.zeros(n, 1)
    e_n[n - 1] = 1
    return (alpha * O.inv() * e_n).applyfunc(sp.simplify)


@cache
def derive_observer(plant) -> Observer:
    """Derive the observer of ``plant``'s unmeasured states (module docstring).

    Parameters
    ----------
    plant : Plant
        A plant that declares ``measured``.

    Returns
    -------
    Observer
        The chain, its matrices and the gain, with the eigenvalues of the error dynamics
        verified symbolically.

    Raises
    ------
    ValueError
        No measured states declared, an unknown name, a chain that is not affine in the
        unmeasured states with constant coefficients, more than one measured state in the
        chain, or a chain that is not observable.
    """
    measured = plant.measured_indices
    f = plant.vector_field()
    chain, A, phi = _chain(plant, measured, f)
    in_chain = [r for r, i in enumerate(chain) if i in measured]
    if len(in_chain) != 1:
        raise ValueError(f"{plant.name}: the observed chain {chain} must hold exactly one "
                         f"measured state, it holds {len(in_chain)}")
    lam = sp.exp(-OMEGA_O * TS)
    Ad, B0, B1 = _hold_matrices(A)
    L = _current_estimator_gain(Ad, in_chain[0], LAMBDA)
    obs = Observer(chain, in_chain[0], measured, A, phi, Ad, B0, B1, L, lam)
    z = sp.Symbol("z")
    got = sp.expand(sp.simplify(obs.error_matrix().charpoly(z).as_expr()))
    if sp.simplify(got - sp.expand((z - LAMBDA) ** obs.n)) != 0:
        raise ValueError(f"{plant.name}: the observer's error polynomial is {got}, "
                         f"not (z - {LAMBDA})^{obs.n}")
    return obs
