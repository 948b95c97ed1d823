
"""The region where the nested controller provably never needs more than u_max.

Derivation (docs/CONTROLLERS.md, "Voltage limit in the design").  The nested law is
u = (y*''' + v - h)/p with v = omega^3 (-q3 - K sat_alpha((q2 + sat_beta(q1))/K)), q the
scaled coordinates q = T diag(1, 1/omega, 1/omega^2) e.  The outer saturation bounds the
correction, |v + omega^3 q3| <= omega^3 alpha K, hence everywhere

    |u| <= B(x, t) = (|y*''' - h| + omega^3 (|q3| + alpha K)) / |p|.           (B)

Inside the linear region Lambda = {|q1| <= beta, |q2 + q1| <= alpha K} neither
saturation is active, v = -omega^3 (q1 + q2 + q3), and along the (exact-model,
unclipped) closed loop q' = -omega A q with A = [[1, 0, 0], [1, 1, 0], [1, 1, 1]]
(:func:`linear_closed_loop`), so V = |q|^2 / 2 (the paper's (30)) has
V' = -omega q^T A_s q <= -omega lambda_min(A_s) |q|^2 < 0 (A_s = (A + A^T)/2, eigenvalues
1/2, 1/2, 2).  Hence a sublevel set Omega_c = {V <= c} inside Lambda and inside the
set where the voltage needed is <= u_max at every time of the reference is forward
invariant, the limit never clips along a run started in it, and the error decays.
:func:`guaranteed_radius` finds the largest such c (as the radius rho = sqrt(2 c)) over
a grid of directions, radii and reference times, for the bound (B) and for the exact
|u| of the linear region (sharper: (B) bounds |v| by the saturation level even where the
saturation is inactive).

Everything is evaluated from the derivation (the nested controller's law, h, p and the
flat map in flat coordinates), lambdified once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from ..controllers import default_gains, get_controller
from ..controllers import nested as N
from ..controllers.base import REF
from ..plants import default_plant
from ..references import REFERENCES
from ..references import t as T
from ..runtime.simulation import simulate
from ..symbolic.flatness import derive
from .compare import scaled_omega

__all__ = ["unsaturate", "linear_closed_loop", "symbols_of_region", "guaranteed_radius",
           "RegionResult", "initial_states", "region_map", "reference_at", "RegionCheck",
           "check_region", "REGION_CASES", "VoltageRegion", "voltage_region"]


def unsaturate(expr: sp.Expr) -> sp.Expr:
    """``expr`` with every saturation Min(l, Max(-l, s)) replaced by its argument s."""
    if isinstance(expr, sp.Min) and len(expr.args) == 2:
        for a in expr.args:
            if isinstance(a, sp.Max) and len(a.args) == 2:
                other = next(b for b in expr.args if b is not a)
                inner = [b for b in a.args if sp.simplify(b + other) != 0]
                if len(inner) == 1:
                    return unsaturate(inner[0])
    if expr.args:
        return expr.func(*[unsaturate(a) for a in expr.args])
    return expr


def _nested():
    d = derive(default_plant())
    return d, get_controller("nested").derive(d), N


def linear_closed_loop() -> sp.Matrix:
    """The matrix A of q' = -omega A q in the linear region, derived from the nested
    controller's v with the saturations removed, on the exact chain e''' = v."""
    _, _, N = _nested()
    q = sp.Matrix(sp.symbols("q1:4", real=True))
    w = N.omega
    TD = N.T_MATRIX * sp.diag(1, 1 / w, 1 / w**2)
    e = TD.inv() * q
    v = unsaturate(N.virtual_input(q))
    qdot = TD * sp.Matrix([e[1], e[2], v])
    return sp.simplify(-qdot.jacobian(q) / w)


@cache
def symbols_of_region():
    """Lambdified pieces, in flat coordinates F and reference r = (r0..r3):
    ``q(F, r, gains)``, ``bound(F, r, params, gains)`` (B), ``u(F, r, params, gains)``
    (the law), ``W(F, params)`` (the magnetic term: > 0 for a real current)."""
    d, law, N = _nested()

    X = d.plant.state_symbols
    P = d.plant.params.symbols
    G = N.GAINS.symbols
    K, alpha, _, w = G
    q = law.parts["q"]
    h, p = law.parts["h"], law.p
    bound = (sp.Abs(REF[3] - h) + w**3 * (sp.Abs(q[2]) + alpha * K)) / sp.Abs(p)
    F = d.FLAT
    to_flat = d.to_flat
    args = (tuple(F), tuple(REF), tuple(P), tuple(G))
    lam = dict(
        q=sp.lambdify(args, [to_flat(e) for e in q], "numpy"),
        bound=sp.lambdify(args, to_flat(bound), "numpy"),
        u=sp.lambdify(args, to_flat(law.u), "numpy"),
        W=sp.lambdify(args, d.magnetic(F), "numpy"),
        x=sp.lambdify(args, list(d.flat_inverse(1)), "numpy"),
        F=sp.lambdify((tuple(X), tuple(P)), list(d.flat_map), "numpy"))
    return lam


@cache
def _sine():
    ref = REFERENCES["sine"]
    return ref, sp.lambdify((T, *ref.vector.symbols), ref.derivatives(), "numpy")


def reference_at(t, params=None) -> np.ndarray:
    """(r0, r1, r2, r3) of the sine reference at times ``t`` (shape (len(t), 4)), from the
    reference's declaration."""
    ref, f = _sine()
    vals = ref.vector.defaults if params is None else params
    out = f(np.asarray(t, float), *vals)
    return np.column_stack([np.broadcast_to(np.asarray(o, float), np.shape(t)) for o in out])


def _directions(n: int, seed: int = 0) -> np.ndarray:
    """n unit vectors of R^3, a Fibonacci lattice (deterministic, evenly spread)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = math.pi * (1 + 5 ** 0.5) * k
    r = np.sqrt(1 - z**2)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _flat_of(q: np.ndarray, r: np.ndarray, omega: float) -> np.ndarray:
    """F = r[:3] + (T D)^-1 q (rows)."""
    TD = np.array(N.T_MATRIX.tolist(), float) @ np.diag([1.0, 1 / omega, 1 / omega**2])
    return r[:, :3] + q @ np.linalg.inv(TD).T


@dataclass
class RegionResult:
    """The guaranteed radius for one (gains, u_max) and one bound."""

    omega: float
    u_max: float
    which: str  # "bound" (B) or "exact" (|u| of the linear region)
    rho: float  # sqrt(2 c) of the largest sublevel set found (0: none on the grid)
    rho_linear: float  # radius of the largest ball in the linear region
    limiting: str  # what stops it: "linear region", "voltage", "no real current"
    n_dirs: int
    n_times: int
    u_ref_peak: float  # peak |u| of the reference itself (q = 0)


def _violations(rho, dirs, r, lam, P, G, u_max, which, beta, aK):
    q = np.repeat(dirs * rho, len(r), axis=0)
    rr = np.tile(r, (len(dirs), 1))
    F = _flat_of(q, rr, G[3])
    cols = (tuple(F.T), tuple(rr.T), tuple(P), tuple(G))
    lin = (np.abs(q[:, 0]) <= beta) & (np.abs(q[:, 1] + q[:, 0]) <= aK)
    W = np.asarray(lam["W"](*cols), float) * np.ones(len(q))
    # a real current, and on the reference's side of the zero air gap: sin x1 > 0 (the
    # reference lies in (0, pi); a ball reaching x1 < 0 is not inside one admissible
    # component, and a run started there crosses the gap)
    real = (W > 0) & (np.sin(F[:, 0]) > 1e-6)
    with np.errstate(all="ignore"):
        need = np.abs(np.asarray(lam["bound" if which == "bound" else "u"](*cols), float))
    volt = real & (need <= u_max)
    return (~lin).any(), (~real).any(), (~volt & real).any()


def guaranteed_radius(u_max: float = 30.0, omega: float = 1.0, which: str = "bound",
                      n_dirs: int = 400, n_times: int = 64, n_radii: int = 120,
                      refine: int = 40) -> RegionResult:
    """Largest rho (grid) such that every sampled q with |q| <= rho, at every sampled time
    of one reference period, lies in the linear region, has a real current and needs
    |u| <= u_max (by the bound (B), or exactly with ``which="exact"``).

    Raises
    ------
    ValueError
        For u_max <= 0, omega <= 0 or an unknown ``which``.
    """
    if not (u_max > 0 and omega > 0):
        raise ValueError(f"need u_max > 0 and omega > 0, got u_max={u_max!r}, omega={omega!r}")
    if which not in ("bound", "exact"):
        raise ValueError(f"which must be 'bound' or 'exact', got {which!r}")
    lam = symbols_of_region()
    plant = default_plant()
    P = np.asarray(plant.params.defaults, float)
    g = default_gains("nested", plant).replace(omega=float(omega))
    G = np.array([g.K, g.alpha, g.beta, g.omega], float)
    beta, aK = g.beta, g.alpha * g.K
    rho_lin = min(beta, aK / math.sqrt(2.0))  # largest ball in Lambda

    w_ref = REFERENCES["sine"].vector.defaults[2]
    t = np.linspace(0.0, 2 * math.pi / w_ref, n_times, endpoint=False)
    r = reference_at(t)
    dirs = _directions(n_dirs)
    F0 = _flat_of(np.zeros((len(r), 3)), r, omega)
    cols0 = (tuple(F0.T), tuple(r.T), tuple(P), tuple(G))
    u_ref_peak = float(np.max(np.abs(lam["u"](*cols0))))

    def bad(rho):
        lin, real, volt = _violations(rho, dirs, r, lam, P, G, u_max, which, beta, aK)
        return ("linear region" if lin else "no real current" if real else
                "voltage" if volt else None)

    if bad(0.0):
        return RegionResult(omega, u_max, which, 0.0, rho_lin, bad(0.0), n_dirs, n_times,
                            u_ref_peak)
    radii = np.geomspace(1e-5, rho_lin * 1.001, n_radii)
    lo, hi, why = 0.0, None, "linear region"
    for rho in radii:
        b = bad(rho)
        if b:
            hi, why = rho, b
            break
        lo = rho
    if hi is not None:
        for rho in np.linspace(lo, hi, refine + 2)[1:-1]:
            b = bad(rho)
            if b:
                why = b
                break
            lo = rho
    return RegionResult(omega, u_max, which, float(lo), rho_lin, why, n_dirs, n_times,
                        u_ref_peak)


def initial_states(rho: float, omega: float = 1.0, n: int = 32, t0: float = 0.0,
                   seed: int = 2026) -> np.ndarray:
    """``n`` states x0 with |q(x0, t0)| = rho (random directions, seeded): starts on the
    boundary of the sublevel set, at time t0 of the sine reference."""
    lam = symbols_of_region()
    plant = default_plant()
    P = np.asarray(plant.params.defaults, float)
    g = default_gains("nested", plant).replace(omega=float(omega))
    G = np.array([g.K, g.alpha, g.beta, g.omega], float)
    d = np.random.default_rng(seed).normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = np.repeat(reference_at(np.array([t0])), n, axis=0)
    F = _flat_of(d * rho, r, omega)
    with np.errstate(invalid="ignore"):  # no real current: nan, dropped by the caller
        x = lam["x"](*(tuple(F.T), tuple(r.T), tuple(P), tuple(G)))
    return np.column_stack([np.broadcast_to(np.asarray(c, float), (n,)) for c in x])


def region_map(x1: np.ndarray, x3: np.ndarray, omega: float = 1.0, t0: float = 0.0):
    """On the (x1, x3) grid at t0: ``(slice, shadow)``, |q| at x2 = 0 and min over x2 of
    |q| (the projection of a ball |q| <= rho onto the (x1, x3) plane is shadow <= rho)."""
    lam = symbols_of_region()
    plant = default_plant()
    P = np.asarray(plant.params.defaults, float)
    g = default_gains("nested", plant).replace(omega=float(omega))
    G = np.array([g.K, g.alpha, g.beta, g.omega], float)
    A1, A3 = np.meshgrid(x1, x3, indexing="ij")
    r = reference_at(np.array([t0]))[0]
    with np.errstate(all="ignore"):
        F = [np.asarray(c, float) * np.ones_like(A1) for c in
             lam["F"]((A1, np.zeros_like(A1), A3), tuple(P))]

    def q_of(f2):
        return np.stack([np.asarray(c, float) * np.ones_like(A1) for c in
                         lam["q"]((F[0], f2, F[2]), tuple(r), tuple(P), tuple(G))], axis=-1)

    with np.errstate(all="ignore"):  # the column x1 = 0 (zero air gap) is nan
        a = q_of(F[1])  # q at x2 = 0
        b = q_of(F[1] + 1.0) - a  # q is affine in x2 = F2
    slice_ = np.linalg.norm(a, axis=-1)
    shadow = np.sqrt(np.maximum(0.0, slice_**2 - np.sum(a * b, axis=-1) ** 2
                                / np.sum(b * b, axis=-1)))
    return slice_, shadow


@dataclass
class RegionCheck:
    """Closed-loop runs started on the sphere |q(x0, 0)| = scale * rho (no voltage limit:
    the logged u is the unclipped one)."""

    scale: float
    n: int  # runs (directions whose start has a real current)
    completed: int
    peak_u: np.ndarray  # max |u| over the logged steps of each run (nan if it stopped)
    clipped: int  # runs whose peak |u| exceeds u_max (or that stopped)
    v_ratio: float  # max over runs and steps of V(t) / V(0) (inside: <= 1 expected)


def check_region(rho: float, u_max: float, omega: float = 1.0, scale: float = 0.98,
                 n: int = 16, t_final: float = 16.0, workers: int | None = None) -> RegionCheck:
    """Simulate ``n`` runs from |q| = scale * rho at t = 0 (sine reference, exact model,
    continuous time, no limit) and measure the unclipped peak |u| and V(t) / V(0)."""
    from concurrent.futures import ThreadPoolExecutor


    x0s = initial_states(scale * rho, omega, n)
    x0s = x0s[np.all(np.isfinite(x0s), axis=1)]  # outside, some directions have no current
    lam = symbols_of_region()
    P = np.asarray(default_plant().params.defaults, float)
    g = default_gains("nested", default_plant()).replace(omega=float(omega))
    G = np.array([g.K, g.alpha, g.beta, g.omega], float)

    def one(x0):
        r = simulate("nested", "sine", tuple(map(float, x0)), t_final=t_final,
                     omega=float(omega))
        if not r.completed:
            return math.nan, math.inf
        F = lam["F"](tuple(r.x.T), tuple(P))
        ref = reference_at(r.t)
        q = np.column_stack([np.asarray(c, float) * np.ones(len(r.t)) for c in
                             lam["q"](tuple(F), tuple(ref.T), tuple(P), tuple(G))])
        V = np.sum(q**2, axis=1)
        return float(np.max(np.abs(r.u))), float(np.max(V) / V[0])

    with ThreadPoolExecutor(max_workers=workers) as pool:
        got = list(pool.map(one, x0s))
    peak = np.array([a for a, _ in got], dtype=float)
    ratio = max(b for _, b in got) if got else math.nan
    clipped = int(np.sum(~(peak <= u_max)))
    return RegionCheck(scale, len(x0s), int(np.sum(np.isfinite(peak))), peak, clipped, ratio)


#: the rows of the voltage-region table: (omega: None = the rig rule's, u_max)
REGION_CASES = ((1.0, 30.0), (1.0, 40.0), (1.0, 60.0), (None, 30.0), (None, 40.0),
                (None, 60.0))


@dataclass
class VoltageRegion:
    """The guaranteed no-clip region of the nested controller (analysis.voltage_region):
    per (omega, u_max) the radius by the bound (B) and by the exact linear-region |u|,
    and closed-loop runs started inside (0.98 rho) and outside (3 rho) that region."""

    omega_scaled: float
    #: (omega, u_max) -> {"bound": RegionResult, "exact": RegionResult,
    #: "checks": {(which, scale): RegionCheck}}
    cases: dict
    n_check: int


def voltage_region(n_check: int = 16, workers: int | None = None) -> VoltageRegion:
    """Radii of the guaranteed region for every case of ``REGION_CASES`` and the check."""
    w_s = scaled_omega()
    cases = {}
    for om, um in REGION_CASES:
        w = w_s if om is None else om
        res = {which: guaranteed_radius(um, w, which, n_dirs=200, n_times=32)
               for which in ("bound", "exact")}
        checks = {}
        for which, rr in res.items():
            if rr.rho > 0:
                for scale in (0.98, 3.0):
                    checks[which, scale] = check_region(rr.rho, um, w, scale, n_check,
                                                           workers=workers)
        cases[w, um] = dict(res, checks=checks)
    return VoltageRegion(w_s, cases, n_check)
