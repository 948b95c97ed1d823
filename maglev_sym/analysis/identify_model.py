"""The model :mod:`maglev_sym.analysis.identify` fits: which of a plant's parameters data
can tell apart, and the plant simulated on many segments at once, with its sensitivities.

Identifiability.  Every row of the declared vector field f(x, u) is expanded into terms
c(p) b(x, u), a coefficient in the parameters times a function of the state and the
input.  The coefficients (grouped by b) are the *combinations* the dynamics see, and no
data, however rich, separate the parameters further: the beam balance sees Ce/(J l^2),
m g r/J, 1/L and R/L; the levitated ball g, C/m, 1/L and R/L.  A set of parameters can
be fitted (the others held at known values) when the exponent matrix
E[k, j] = d ln|c_k| / d ln p_j (integers: the combinations are monomials) has full
column rank on it.  The default set (:func:`default_fit`) is the parameters whose unit
is electromagnetic (A, H, ohm, V: the coil and the magnet, which differ from one rig to
the next and drift with temperature), then, for each combination none of those enters,
its mass (unit kg) if it has one: Ce, m, R, L for the beam balance (J, l, r, g are held:
geometry, inertia and gravity are measured otherwise) and C, L, R for the ball (the
dynamics see only C/m: m is weighed, and g is g).

Simulation.  :class:`SegmentModel` integrates x' = f(x, u, p) by RK4 on S segments in
parallel (NumPy arrays, one column per segment), u held between samples (zero-order
hold), together with the sensitivities of the state to the segment's initial state and
to ln p (RK4 applied to the variational equations, which is the exact derivative of
the RK4 map).
"""

from __future__ import annotations

import re
from functools import cache, lru_cache

import numpy as np
import sympy as sp

from ..plants import Plant

__all__ = ["combinations", "exponent_matrix", "default_fit", "checked_fit", "measured",
           "SegmentModel", "segment_model"]

#: unit words of the coil and the magnet's parameters
ELECTROMAGNETIC_UNITS = ("A", "H", "ohm", "V", "Wb", "T")


def measured(plant: Plant) -> tuple[int, ...]:
    """State indices a rig measures: the flat output (position, first) and the current
    (last); the other states (the rate) are not measured."""
    return (0, plant.current_index)


@cache
def combinations(plant: Plant) -> tuple[tuple[int, sp.Expr, sp.Expr], ...]:
    """``(row, basis b(x, u), coefficient c(p))`` of every term of f with a parameter in
    its coefficient (terms of one row with the same basis are summed)."""
    params = set(plant.params.symbols)
    xs = (*plant.state_symbols, plant.u)
    out = []
    for i, row in enumerate(plant.vector_field()):
        groups: dict = {}
        for term in sp.Add.make_args(sp.expand(row)):
            coeff, basis = term.as_independent(*xs, as_Add=False)
            groups[basis] = groups.get(basis, 0) + coeff
        out += [(i, b, sp.simplify(c)) for b, c in groups.items() if c.free_symbols & params]
    return tuple(out)


@cache
def exponent_matrix(plant: Plant) -> np.ndarray:
    """E[k, j] = d ln|c_k| / d ln p_j at the declared values (combinations x parameters)."""
    syms, vals = plant.params.symbols, dict(zip(plant.params.symbols, plant.params.defaults))
    rows = []
    for _, _, c in combinations(plant):
        rows.append([float((s * sp.diff(c, s) / c).subs(vals)) for s in syms])
    return np.array(rows, dtype=float).reshape(-1, len(syms))


def _electromagnetic(unit: str) -> bool:
    return any(w in ELECTROMAGNETIC_UNITS for w in re.findall(r"[A-Za-z]+", unit))


def default_fit(plant: Plant) -> tuple[str, ...]:
    """The parameters fitted by default (see the module docstring), in declared order."""
    E = exponent_matrix(plant)
    fields = plant.params.fields
    seen = E.any(axis=0)
    fit = {j for j, f in enumerate(fields) if seen[j] and _electromagnetic(f.unit)}
    for k in range(E.shape[0]):
        if not any(E[k, j] for j in fit):
            fit |= {next((j for j, f in enumerate(fields) if E[k, j] and f.unit == "kg"),
                         None)} - {None}
    return tuple(f.name for j, f in enumerate(fields) if j in fit)


def checked_fit(plant: Plant, fit=None) -> tuple[str, ...]:
    """``fit`` (default :func:`default_fit`) in declared order, checked: known names, each
    seen by the dynamics, separately identifiable together.

    Raises
    ------
    ValueError
        An unknown or repeated name, an empty set, a parameter the dynamics do not see,
        or parameters that enter only through the same combinations.
    """
    names = plant.params.names
    if fit is None:
        fit = default_fit(plant)
    fit = tuple(fit)
    unknown = [n for n in fit if n not in names]
    if unknown or not fit or len(set(fit)) != len(fit):
        raise ValueError(f"fitted parameters must be distinct names of {plant.name}'s "
                         f"parameters ({', '.join(names)}), got {', '.join(fit) or 'none'}")
    E = exponent_matrix(plant)
    cols = [names.index(n) for n in fit]
    unseen = [n for n, j in zip(fit, cols) if not E[:, j].any()]
    if unseen:
        raise ValueError(f"{', '.join(unseen)}: not in the dynamics of {plant.name}")
    if np.linalg.matrix_rank(E[:, cols]) < len(cols):
        seen = ", ".join(str(c) for _, _, c in combinations(plant))
        raise ValueError(f"{', '.join(fit)} are not separately identifiable: the dynamics "
                         f"of {plant.name} see only {seen}; fit fewer of them")
    return tuple(n for n in names if n in fit)


class SegmentModel:
    """f, df/dx and df/d(ln p) of ``plant`` as NumPy functions, the parameters not in ``fit``
    held at ``values``; :meth:`simulate` runs S segments at once.

    Parameters
    ----------
    plant : Plant
    fit : tuple of str
        The fitted parameters (their values are arguments of :meth:`simulate`).
    values : tuple of float
        Every parameter's value, in declared order (those of ``fit`` are ignored).
    """

    def __init__(self, plant: Plant, fit: tuple[str, ...], values: tuple[float, ...]):
        self.plant, self.fit, self.n, self.n_fit = plant, fit, plant.n, len(fit)
        self.measured = measured(plant)
        syms = dict(zip(plant.params.names, plant.params.symbols))
        pf = [syms[n] for n in fit]
        held = {syms[n]: float(v) for n, v in zip(plant.params.names, values) if n not in fit}
        x = plant.STATE
        f = plant.vector_field().xreplace(held)
        entries = list(f) + list(f.jacobian(x)) + list(f.jacobian(pf) * sp.diag(*pf))
        self._const = [(i, float(e)) for i, e in enumerate(entries) if not e.free_symbols]
        self._var = [i for i, e in enumerate(entries) if e.free_symbols]
        self._fn = sp.lambdify([*plant.state_symbols, plant.u, *pf],
                               [entries[i] for i in self._var], modules="numpy", cse=True)
        self._n_entries = len(entries)

    def _derivatives(self, X, Sx, U, P):
        """(f, d sensitivities / dt) at states X (n, S), sensitivities Sx (n, m, S)."""
        n, S = self.n, X.shape[1]
        buf = np.empty((self._n_entries, S))
        for i, v in self._const:
            buf[i] = v
        for i, v in zip(self._var, self._fn(*X, U, *P)):
            buf[i] = v
        dS = np.einsum("ijs,jks->iks", buf[n:n + n * n].reshape(n, n, S), Sx)
        dS[:, n:, :] += buf[n + n * n:].reshape(n, self.n_fit, S)
        return buf[:n], dS

    def simulate(self, x0: np.ndarray, u: np.ndarray, p, h: float, substeps: int = 1):
        """Run every segment from its initial state.

        Parameters
        ----------
        x0 : ndarray, shape (n, S)
            Initial state of each segment.
        u : ndarray, shape (K, S)
            Input of each segment, held over each sample period.
        p : sequence of float
            Values of the fitted parameters.
        h : float
            Sample period, s.
        substeps : int
            RK4 steps per sample period.

        Returns
        -------
        y : ndarray, shape (K, len(measured), S)
            Measured states at the samples (the first is x0's).
        dy : ndarray, shape (K, len(measured), n + n_fit, S)
            Their derivatives by the initial state, then by ln p of the fitted parameters.
        """
        n, S = x0.shape
        K, m, meas = u.shape[0], n + self.n_fit, list(self.measured)
        X = np.array(x0, dtype=float)
        Sx = np.zeros((n, m, S))
        Sx[:, :n, :] = np.eye(n)[:, :, None]
        y, dy = np.empty((K, len(meas), S)), np.empty((K, len(meas), m, S))
        dt = h / substeps
        with np.errstate(all="ignore"):  # a diverging segment is reported by the caller
            for k in range(K):
                y[k], dy[k] = X[meas], Sx[meas]
                if k == K - 1:
                    break
                for _ in range(substeps):
                    X, Sx = self._rk4(X, Sx, u[k], p, dt)
        return y, dy

    def _rk4(self, X, Sx, U, P, dt):
        k1, s1 = self._derivatives(X, Sx, U, P)
        k2, s2 = self._derivatives(X + 0.5 * dt * k1, Sx + 0.5 * dt * s1, U, P)
        k3, s3 = self._derivatives(X + 0.5 * dt * k2, Sx + 0.5 * dt * s2, U, P)
        k4, s4 = self._derivatives(X + dt * k3, Sx + dt * s3, U, P)
        return (X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4),
                Sx + dt / 6 * (s1 + 2 * s2 + 2 * s3 + s4))

    def jacobian_x(self, x: np.ndarray, u: float, p) -> np.ndarray:
        """df/dx (n, n) at one state ``x`` (for the segment length and the step)."""
        X = np.asarray(x, dtype=float).reshape(self.n, 1)
        Sx = np.zeros((self.n, self.n + self.n_fit, 1))
        Sx[:, :self.n, 0] = np.eye(self.n)
        return self._derivatives(X, Sx, np.array([u]), p)[1][:, :self.n, 0]


@lru_cache(maxsize=64)
def segment_model(plant: Plant, fit: tuple[str, ...], values: tuple[float, ...]) -> SegmentModel:
    """:class:`SegmentModel` of these arguments, built once per process (lambdify takes
    a fraction of a second)."""
    return SegmentModel(plant, fit, values)
