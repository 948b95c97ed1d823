"""Identification from rig data: a plant's parameters fitted to a measured record
(t, u, position x1, current x3) by least squares on its symbolic model, with 95 %
confidence intervals (docs/IDENTIFY.md).

Method (segmented output error).  The record is cut into S segments of K samples; on
each, the model is simulated from the segment's own initial state (unknown, fitted: the
rate is not measured, and the beam balance and the ball are not stable enough to be
simulated open loop over a whole record) with the measured u held between samples.
The residuals are the measured minus the simulated x1 and x3, each channel divided by
its noise level.  :func:`identify` minimises their sum of squares over ln p of the
fitted parameters (:mod:`~maglev_sym.analysis.identify_model` says which) and the S
initial states: ``scipy.optimize.least_squares`` on ln p, the initial states eliminated
by a Levenberg-Marquardt solve of each segment for given p (variable projection: the
reduced Jacobian is the parameter columns projected off the initial-state columns,
segment by segment).  The segment length keeps the model's fastest growth below
e^3 over a segment and gives at least 40 segments; a first fit on segments
:data:`COARSE` times shorter gives the start of the full one.

Noise levels: the weights are the data's own (third differences: var(d^3 e) = 20
sigma^2 for white noise).  The covariance of ln p is the sandwich (Jr^T Jr)^-1 Jr^T V Jr
(Jr^T Jr)^-1, Jr the reduced Jacobian and V each channel's weighted residual variance
(the initial states counted as parameters): the marginal 95 % interval of each
parameter is exp(+-1.96 sigma) about the estimate, and the simultaneous one, which
holds all of them at once with 95 % confidence (the box around the joint confidence
ellipsoid), exp(+-sqrt(chi2_k(0.95)) sigma) for k fitted parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from ..plants import Plant, get_plant
from ..runtime.parameters import plant_params_class
from .identify_model import checked_fit, measured, segment_model

__all__ = ["Identification", "identify", "check_record", "MIN_ROWS", "GROWTH",
           "MIN_SEGMENTS"]

#: fewest samples accepted
MIN_ROWS = 50
#: largest growth e^GROWTH of the model over one segment
GROWTH = 3.0
#: fewest segments (they are simulated in parallel)
MIN_SEGMENTS = 40
#: largest |eigenvalue| * RK4 step
STEP = 0.1
#: a fit that moves ln p by more than this has run away
RUNAWAY = math.log(1e3)
DIVERGES = "the model diverges from the record: the record does not fit this plant"
#: the first fit runs on segments COARSE times shorter (cheaper, less nonlinear)
COARSE = 5


@dataclass
class Identification:
    """The result of :func:`identify` (values in SI units; intervals [low, high]).

    Attributes
    ----------
    plant : Plant
    fit : tuple of str
        The fitted parameters; the others were held at ``values``.
    values : dict
        Every parameter: the estimates of ``fit``, the held values of the others.
    std_log : dict
        Standard error of ln p of each fitted parameter (the relative standard error).
    cov_log : ndarray
        Covariance of ln p of the fitted parameters, in the order of ``fit``.
    marginal, simultaneous : dict
        The 95 % intervals of each fitted parameter: alone, and all at once.
    noise : dict
        Noise level of each measured channel, from the residuals.
    misfit : dict
        Per channel, the residuals' level over the data's own noise level (third
        differences): about 1 when the model fits; much more, the model is wrong.
    """

    plant: Plant
    fit: tuple
    values: dict
    std_log: dict
    cov_log: np.ndarray
    confidence: float
    marginal: dict
    simultaneous: dict
    noise: dict
    misfit: dict
    samples: int
    segments: int
    segment_s: float
    substeps: int
    nfev: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def held(self) -> dict:
        return {n: v for n, v in self.values.items() if n not in self.fit}

    def params(self):
        """The identified parameters as the plant's parameter dataclass (``simulate(params=
        ..., controller_params=...)``)."""
        return plant_params_class(self.plant)(**self.values)

    def covers(self, truth: dict, simultaneous: bool = True) -> bool:
        """Whether every fitted parameter's value in ``truth`` lies in its interval."""
        box = self.simultaneous if simultaneous else self.marginal
        return all(box[n][0] <= truth[n] <= box[n][1] for n in self.fit)


def check_record(t, u, y, plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t`` (N,), ``u`` (N,), ``y`` (N, 2: x1, x3) as float arrays, checked.

    Raises
    ------
    ValueError
        Shapes that differ, fewer than :data:`MIN_ROWS` rows, a value that is not finite,
        a time that does not increase, or samples not uniformly spaced.
    """
    t, u, y = (np.asarray(a, dtype=float) for a in (t, u, y))
    nm = len(measured(plant))
    if t.ndim != 1 or u.shape != t.shape or y.shape != (t.size, nm):
        raise ValueError(f"t, u must be 1-D of one length N and y (N, {nm}); got shapes "
                         f"{t.shape}, {u.shape}, {y.shape}")
    if t.size < MIN_ROWS:
        raise ValueError(f"too few samples: {t.size} < {MIN_ROWS}")
    for name, a in (("t", t), ("u", u), ("y", y)):
        bad = np.flatnonzero(~np.isfinite(a.reshape(t.size, -1)).all(axis=1))
        if bad.size:
            raise ValueError(f"{name} is not finite at sample {bad[0]}")
    dt = np.diff(t)
    if not (dt > 0).all():
        raise ValueError(f"t does not increase at sample {int(np.argmax(dt <= 0)) + 1}")
    h = float(np.median(dt))
    if np.abs(dt - h).max() > 1e-6 * h + 4 * np.finfo(float).eps * np.abs(t).max():
        raise ValueError(f"t is not uniformly sampled: steps from {dt.min():g} to {dt.max():g} s")
    return t, u, y


def _noise_of_differences(y: np.ndarray) -> np.ndarray:
    """Noise level of each column of ``y`` from its third differences (white noise)."""
    d3 = np.diff(y, 3, axis=0)
    floor = 1e-12 * np.abs(y).max(axis=0) + np.finfo(float).tiny
    return np.maximum(np.sqrt(np.mean(d3 ** 2, axis=0) / 20.0), floor)


def _layout(model, t, u, y, p0, segment):
    """(K samples per segment, S segments, RK4 substeps) from the model's eigenvalues at
    points of the record (the rate from the position's slope)."""
    h, n = float(t[1] - t[0]), model.n
    rate = np.gradient(y[:, 0], h)
    grow, radius = 0.0, 0.0
    for i in np.linspace(0, t.size - 1, 21).astype(int):
        x = np.zeros(n)
        x[list(model.measured)] = y[i]
        if n > 2:
            x[1] = rate[i]
        ev = np.linalg.eigvals(model.jacobian_x(x, u[i], p0))
        if np.isfinite(ev).all():
            grow, radius = max(grow, ev.real.max()), max(radius, np.abs(ev).max())
    duration = h * (t.size - 1)
    if segment is None:
        segment = min(GROWTH / grow if grow > 0 else math.inf, duration / MIN_SEGMENTS)
    K = max(int(round(segment / h)), 2 * n)
    S = t.size // K
    if S < 1:
        raise ValueError(f"too few samples: {t.size} for a segment of {K} samples")
    return K, S, max(1, math.ceil(radius * h / STEP))


def _initial_states(model, t, Ys, K):
    """Initial state of each segment: the measured states from the data, the others as
    derivatives of the position (chain form: x_{k+1} = x1^(k)) by a local polynomial."""
    n, S = model.n, Ys.shape[2]
    x0 = np.zeros((n, S))
    x0[list(model.measured)] = Ys[0]
    L = min(K, 25)
    deg = min(3, L - 1)
    tau = (t[1] - t[0]) * np.arange(L)
    coef = np.linalg.lstsq(np.vander(tau, deg + 1, increasing=True), Ys[:L, 0, :], rcond=None)[0]
    for k in range(1, n):
        if k not in model.measured:
            x0[k] = math.factorial(k) * coef[k] if k <= deg else 0.0
    return x0


class _Diverged(Exception):
    """A segment's simulation is not finite, or a parameter ran away."""


class _Problem:
    """The segmented output-error problem at fixed weights, the initial states profiled."""

    def __init__(self, model, Us, Ys, w, h, substeps, x0, p0):
        self.model, self.Us, self.Ys, self.w, self.h, self.sub = model, Us, Ys, w, h, substeps
        self.x0, self.p0, self._key, self.nfev = x0, np.asarray(p0, dtype=float), None, 0
        self._coef = self._q_coef = None

    def residuals(self, x0, p):
        y, dy = self.model.simulate(x0, self.Us, p, self.h, self.sub)
        S = x0.shape[1]
        r = (self.w[None, :, None] * (self.Ys - y)).transpose(2, 0, 1).reshape(S, -1)
        J = (-self.w[None, :, None, None] * dy).transpose(3, 0, 1, 2).reshape(S, r.shape[1], -1)
        return r, J

    def profile(self, q):
        """Initial states that minimise each segment's cost at p = p0 exp(q) (_Diverged if
        a simulation is not finite or a parameter ran away)."""
        q = np.asarray(q, dtype=float)
        key = tuple(q)
        if key == self._key:
            return self._state
        if np.abs(q).max() > RUNAWAY:
            raise _Diverged
        x0 = self.x0
        if self._coef is not None:  # first-order prediction: dx0/dq = -coef
            x0 = x0 - np.einsum("snk,k->ns", self._coef, q - self._q_coef)
        x0, r, J = self._inner(x0, self.p0 * np.exp(q))
        self.x0, self.nfev = x0, self.nfev + 1
        self._key, self._state = key, (r, J)
        return self._state

    def _inner(self, x0, p):
        """Levenberg-Marquardt on every segment's initial state at once."""
        n = self.model.n
        r, J = self.residuals(x0, p)
        cost = np.einsum("sr,sr->s", r, r)
        if not np.isfinite(cost).all():
            raise _Diverged
        lam, stalled = np.full(cost.shape, 1e-6), 0
        for _ in range(100):
            Jn = J[:, :, :n]
            H = np.einsum("srn,srm->snm", Jn, Jn)
            g = np.einsum("srn,sr->sn", Jn, r)
            decrement = np.einsum("sn,sn->s", g, np.linalg.solve(H, g[..., None])[..., 0])
            active = decrement > 1e-10 * cost + 1e-6
            if not active.any() or stalled >= 3:
                break
            Hd = H + lam[:, None, None] * (np.eye(n) * H)
            x_try = x0 - np.linalg.solve(Hd, g[..., None])[..., 0].T
            r2, J2 = self.residuals(x_try, p)
            c2 = np.einsum("sr,sr->s", r2, r2)
            ok = active & (c2 < cost)
            stalled = 0 if ok.any() else stalled + 1
            x0 = np.where(ok, x_try, x0)
            r, J, cost = (np.where(ok[:, None], r2, r), np.where(ok[:, None, None], J2, J),
                          np.where(ok, c2, cost))
            lam = np.where(ok, np.maximum(lam / 10, 1e-12), np.where(active, lam * 10, lam))
        return x0, r, J

    def fun(self, q):
        """The weighted residuals; a huge constant where the model diverges (the step
        is refused), except at the start."""
        try:
            return self.profile(q)[0].ravel()
        except _Diverged:
            if self._key is None:
                raise ValueError(DIVERGES) from None
            return np.full(self._state[0].size, 1e50)

    def jac(self, q):
        """The reduced Jacobian: parameter columns projected off the initial-state ones."""
        r, J = self.profile(q)
        n = self.model.n
        Jn, Jp = J[:, :, :n], J[:, :, n:]
        H = np.einsum("srn,srm->snm", Jn, Jn)
        coef = np.linalg.solve(H, np.einsum("srn,srk->snk", Jn, Jp))
        self._coef, self._q_coef = coef, np.asarray(q, dtype=float)
        return (Jp - np.einsum("srn,snk->srk", Jn, coef)).reshape(-1, Jp.shape[2])

    def solve(self, q0):
        try:
            res = optimize.least_squares(self.fun, q0, jac=self.jac, method="lm",
                                         xtol=1e-10, ftol=1e-12, gtol=1e-12)
        except np.linalg.LinAlgError:
            raise ValueError("the fit is singular: the record does not determine the initial "
                             "states or the parameters (a model that does not fit it, or too "
                             "little excitation)") from None
        if not np.isfinite(res.x).all() or np.abs(res.x).max() > 0.99 * RUNAWAY:
            raise ValueError(f"the fit ran away (a parameter beyond {math.exp(RUNAWAY):g} "
                             "times its start): the record does not fit this plant")
        self.profile(res.x)
        return res.x


def _problem(model, t, u, y, K, h, sub, sigma0, p0) -> _Problem:
    """The problem on the first S = N // K segments of K samples."""
    S = t.size // K
    Ys = y[:K * S].reshape(S, K, -1).transpose(1, 2, 0)
    return _Problem(model, u[:K * S].reshape(S, K).T, Ys, 1.0 / sigma0, h, sub,
                    _initial_states(model, t, Ys, K), p0)


def identify(t, u, y, plant: str | Plant | None = None, fit=None, values=None,
             segment: float | None = None, confidence: float = 0.95) -> Identification:
    """Fit the parameters ``fit`` of ``plant`` to a record; see the module docstring.

    Parameters
    ----------
    t, u : array_like, shape (N,)
        Sample times (uniform, s) and the input (V) held over each sample period.
    y : array_like, shape (N, 2)
        The measured position x1 and current x3.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    fit : sequence of str, optional
        The parameters to fit (default: ``identify_model.default_fit``).
    values : dict, optional
        Values of the parameters held (and the start of the fitted ones); default: the
        declared values.
    segment : float, optional
        Segment length, s (default: see the module docstring).
    confidence : float
        Level of the intervals, in (0, 1).

    Raises
    ------
    ValueError
        A bad record (:func:`check_record`), bad names (``checked_fit``), a bad level or
        segment, or a model that diverges from the data.
    """
    plant = get_plant(plant)
    fit = checked_fit(plant, fit)
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if segment is not None and not (math.isfinite(segment) and segment > 0):
        raise ValueError(f"segment must be a finite number of seconds > 0, got {segment!r}")
    start = plant_params_class(plant)(**(values or {}))
    vals = tuple(float(v) for v in start.as_array())
    t, u, y = check_record(t, u, y, plant)
    model = segment_model(plant, fit, vals)
    p0 = np.array([vals[plant.params.names.index(n)] for n in fit])
    K, S, sub = _layout(model, t, u, y, p0, segment)
    n_use, h = K * S, float(t[1] - t[0])
    sigma0 = _noise_of_differences(y[:n_use])
    q = np.zeros(len(fit))
    if K // COARSE >= 2 * model.n:  # short segments first: a start for the long ones
        q = _problem(model, t, u, y, K // COARSE, h, sub, sigma0, p0).solve(q)
    prob = _problem(model, t, u, y, K, h, sub, sigma0, p0)
    q = prob.solve(q)
    r = prob.fun(q).reshape(S, K, -1)
    Jr = prob.jac(q)
    n_par, n_res = len(fit) + model.n * S, r.size
    # each channel's weighted residual variance (the initial states and p counted), and
    # the covariance of the estimate for it (the weights were the data's noise levels)
    v = (r ** 2).sum(axis=(0, 1)) / (S * K * (1 - n_par / n_res))
    Jc = Jr.reshape(S, K, len(v), -1)
    inv = np.linalg.inv(Jr.T @ Jr)
    cov = inv @ np.einsum("skci,c,skcj->ij", Jc, v, Jc) @ inv
    return _result(plant, fit, start, p0 * np.exp(q), cov, confidence, np.sqrt(v) * sigma0,
                   sigma0, n_use, S, K * h, sub, prob.nfev)


def _result(plant, fit, start, p, cov, confidence, sigma, sigma0, n_use, S, seg, sub, nfev):
    std = np.sqrt(np.diag(cov))
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    zs = math.sqrt(float(stats.chi2.ppf(confidence, len(fit))))
    values = {n: float(v) for n, v in zip(plant.params.names, start.as_array())}
    values.update({n: float(v) for n, v in zip(fit, p)})
    names = [plant.state[i].name for i in measured(plant)]
    return Identification(
        plant, fit, values, {n: float(s) for n, s in zip(fit, std)}, cov, confidence,
        {n: (float(v * math.exp(-z * s)), float(v * math.exp(z * s))) for n, v, s in zip(fit, p, std)},
        {n: (float(v * math.exp(-zs * s)), float(v * math.exp(zs * s)))
         for n, v, s in zip(fit, p, std)},
        dict(zip(names, map(float, sigma))), dict(zip(names, map(float, sigma / sigma0))),
        n_use, S, float(seg), sub, nfev)
