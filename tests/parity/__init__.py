"""Parity samples of every generated function of every plant, from the declarations.

:func:`sample` draws the arguments of one function (its argument kinds, ``spec.args``):
states in every region of the singular set (regular, low current around the current at
which |p| = p_min, near the gap threshold, on it), references that are the flat image of a
nearby state in the controller's model (so a reference state with a real current exists),
gains and reference parameters around the plant's defaults and on the boundaries of their
declared constraints, inadmissible rows of each validated argument, voltage limits and
runtime limits around each point's own |u|, gap, p and current.  Nothing names a plant or
a controller; a function family's special regions are added by a module of
``parity/controller/`` or ``parity/reference/`` named after the controller or the
reference (a ``refine(ctx)`` function), when there is one: a new controller is sampled
the moment it is declared.

:func:`expected_status` is the oracle of the statuses: the contract of ``contract.py``
(which checks, in which order), the validity of each argument from its declared constraints
evaluated through ``lambdify`` (a path independent of the C printer), the gap, p and the
radicand from :mod:`parity.formulas` (hand formulas for the beam and the ball).
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from contract import NONFINITE, OK, OVERFLOW, PARAM, REJECTS, contract, controller_of, validated
from tolerances import sympy_env

from maglev_sym.codegen.kinds import arg_kinds, limits_vector
from maglev_sym.controllers import controllers, default_gains
from maglev_sym.references import REFERENCES

from .draws import around, invalid_rows, regular_states, signed, states_at_gap
from .formulas import formulas

__all__ = ["sample", "expected_status", "expected_rejections", "run", "lambdified",
           "SENTINEL", "N_MAIN"]

SENTINEL = -123456.789
#: rows of a sample: regular, low current, near the singular set, on it
N_MAIN, N_LOW, N_NEAR, N_SING = 9000, 1000, 1800, 300
#: inadmissible rows per validated argument; rows refined by a family module
N_INVALID, N_REFINED = 150, 3500
#: arguments that may be +inf ("no limit"): their NaN is an invalid parameter, not status 1
MAY_BE_INFINITE = {"umax", "limits"}


@dataclass
class Context:
    """What a refinement module sees: the plant, its formulas, the arguments by kind (to
    modify in place), the controller's model parameters and the rows it may change."""

    plant: object
    form: object
    rng: np.random.Generator
    args: dict
    model: np.ndarray
    rows: slice = field(default_factory=lambda: slice(0, N_REFINED))

    def errors(self, rows=None):
        """e = F(x) - (y*, y*', ...) of ``rows`` (in the controller's model)."""
        rows, n = self.rows if rows is None else rows, self.plant.n
        x, ref = self.args[self.state_key], self.args["ref"]
        return self.form.flat(x[rows, :n], self.model[rows]) - ref[rows, :n]

    def set_errors(self, e, rows=None):
        """Set the reference of ``rows`` so that F(x) - (y*, y*', ...) = e."""
        rows, n = self.rows if rows is None else rows, self.plant.n
        x = self.args[self.state_key]
        self.args["ref"][rows, :n] = self.form.flat(x[rows, :n], self.model[rows]) - e

    @property
    def state_key(self):
        return next(k for k in self.args if k == "x" or k.startswith("xa_"))


def _states(plant, form, rng, model):
    """Regular rows, then low-current, near-singular and singular ones."""
    n = N_MAIN + N_LOW + N_NEAR + N_SING
    x = regular_states(plant, rng, n)
    lo = slice(N_MAIN, N_MAIN + N_LOW)
    unit = x[lo].copy()
    unit[:, -1] = 1.0  # p is proportional to the current: |p| = p_min at i_star
    i_star = form.p_min / np.abs(form.p(unit, model[lo]))
    x[lo, -1] = signed(rng, N_LOW, 1, 1) * i_star * 10.0 ** rng.uniform(-3, 3, N_LOW)
    ne = slice(N_MAIN + N_LOW, N_MAIN + N_LOW + N_NEAR)
    x[ne] = states_at_gap(plant, rng, x[ne], form.gap_min * 10.0 ** rng.uniform(1, 3, N_NEAR))
    i0 = abs(plant.state[-1].default)
    x[ne, -1] = signed(rng, N_NEAR, 1, 1) * i0 * 10.0 ** rng.uniform(-6, -2, N_NEAR)
    sg = slice(N_MAIN + N_LOW + N_NEAR, n)
    s = signed(rng, N_SING, 0.0, 0.9) * form.gap_min * rng.integers(0, 2, N_SING)
    x[sg] = states_at_gap(plant, rng, x[sg], s)
    return x


def _scale_n(plant, form):
    """The size of the magnetic term at the nominal point (the scale of y*''')."""
    x0 = np.array([[f.default for f in plant.state]])
    P0 = plant.params.defaults[None]
    return float(abs(form.radicand(form.flat(x0, P0), P0)[0]))


def _reference(plant, form, x, model, rng):
    """The flat image of x (1 + d), d over decades (so x is near the reference state at
    some rows, far at others); where that image is not finite, x (1 + d) itself."""
    n, k = len(x), plant.n
    d = rng.uniform(-1, 1, (n, k)) * 10.0 ** rng.uniform(-6, -0.5, (n, 1))
    x_ref = x[:, :k] * (1 + d)
    ref = form.flat(x_ref, model)
    bad = ~np.all(np.isfinite(ref), axis=1)
    ref[bad] = x_ref[bad]
    return np.column_stack([ref, rng.uniform(-4, 4, n) * _scale_n(plant, form)])


def _flat_points(plant, form, x, P, rng):
    """F: flat images of states with currents over six decades (the radicand from ~1e-9
    to ~1e3 times its nominal size), the last 500 with the magnetic term reflected (no
    real current: the domain check)."""
    i0 = abs(plant.state[-1].default)
    x = x.copy()
    m = N_MAIN + N_LOW  # (no low-current rows: W would be below its own rounding)
    x[:m, -1] = signed(rng, m, 1, 1) * i0 * 10.0 ** rng.uniform(-4.5, 1.5, m)
    F = form.flat(x, P)
    z = x.copy()
    z[:, -1] = 0.0
    F0 = form.flat(z, P)
    F[N_MAIN - 500:N_MAIN, -1] = 2 * F0[N_MAIN - 500:N_MAIN, -1] - F[N_MAIN - 500:N_MAIN, -1]
    bad = ~np.all(np.isfinite(F), axis=1)
    F[bad, 1:] = x[bad, 1:]
    return F


def _time(ref_name, rng, n):
    times = [abs(f.default) for f in REFERENCES[ref_name].vector.fields if f.unit == "s"]
    return rng.uniform(-2, 2, (n, 1)) * max([1.0] + times)


def _refinement(package, name):
    mod = f"{__name__}.{package}.{name}"
    return importlib.import_module(mod) if importlib.util.find_spec(mod) else None


def _base_args(plant, spec, form, rng):
    kinds = arg_kinds(plant)
    P = around(plant.params, plant.params.defaults, rng, N_MAIN + N_LOW + N_NEAR + N_SING, 0.35)
    n = len(P)
    Pc = around(plant.params, plant.params.defaults, rng, n, 0.35)
    model = Pc if "plant_ctrl" in spec.args else P
    x = _states(plant, form, rng, model)
    if "low_gain" not in spec.checks:
        x[:300, -1] = 0.0  # zero current: a valid state of the plant functions
    args = {}
    for key in spec.args:
        if key == "x":
            args[key] = x
        elif key.startswith("xa_"):
            nz = len(kinds[key]) - plant.n
            args[key] = np.column_stack([x, signed(rng, n * nz, 1, 1).reshape(n, nz)
                                         * 10.0 ** rng.uniform(-3, 0.5, (n, nz))])
        elif key in ("plant", "plant_ctrl"):
            args[key] = P if key == "plant" else Pc
        elif key == "ref":
            args[key] = _reference(plant, form, x, model, rng)
        elif key == "u":
            u0 = max(abs(plant.input.default), 5.0)
            args[key] = rng.uniform(-10, 10, (n, 1)) * u0
        elif key == "F":
            args[key] = _flat_points(plant, form, x, P, rng)
        elif key == "t":
            args[key] = _time(spec.args[1], rng, n)
        elif key in REFERENCES:
            args[key] = around(kinds[key].vector, plant.default_reference(REFERENCES[key]),
                               rng, n)
        elif key in controllers():
            args[key] = around(kinds[key].vector, default_gains(key, plant).as_array(), rng, n)
    return args, model


def _unlimited_u(lib, spec, args, key, no_limit):
    """|u| of every row with no voltage limit (the output named u; NaN where rejected)."""
    trial = {**args, key: no_limit}
    out, st = lib.batch(spec.name, *[trial[k] for k in spec.args], check=False)
    j = [name for name, _ in spec.outputs].index("u")
    return np.where(st == OK, np.abs(out[:, j]), np.nan)


def _limit_around(rng, u):
    """+inf at half the rows, else |u| / 2 or 2 |u| (clipped or not)."""
    lim = np.abs(u) * rng.choice([0.5, 2.0], len(u))
    lim = np.where(np.isfinite(lim), np.maximum(lim, 1e-3), 1.0)
    return np.where(rng.uniform(size=len(u)) < 0.5, np.inf, lim)


def _limits(plant, form, lib, spec, args, rng):
    """Per row a quarter each: the default thresholds, gap_min around the row's |gap|,
    p_min around its |p|, i_min around its |current|; u_max as a voltage limit."""
    lv = limits_vector(plant)
    x = args[spec.args[0]][:, :plant.n]
    n = len(x)
    lim = np.tile(lv.defaults, (n, 1))
    u = _unlimited_u(lib, spec, args, "limits", lim)
    which = rng.integers(0, 4, n)
    f = 10.0 ** rng.uniform(-1, 1, n)
    for k, (name, value) in enumerate((("gap_min", np.abs(form.gap(x))),
                                        ("p_min", np.abs(form.p(x, args["plant"]))),
                                        ("i_min", np.abs(x[:, -1]))), start=1):
        sel = (which == k) & np.isfinite(value) & (value > 0)
        lim[sel, lv.index(name)] = np.maximum(value[sel] * f[sel], 1e-300)
    lim[:, lv.index("u_max")] = _limit_around(rng, u)
    return lim


def _invalidate(plant, args, spec, rng):
    """Replace a block of regular rows of each validated argument by inadmissible ones."""
    kinds = arg_kinds(plant)
    blocks = [k for k in spec.args if validated(k)]
    for j, key in enumerate(blocks):
        rows = slice(N_MAIN - (j + 1) * N_INVALID, N_MAIN - j * N_INVALID)
        vec = kinds[key].vector
        center = (default_gains(key, plant).as_array() if key in controllers()
                  else plant.default_reference(REFERENCES[key]) if key in REFERENCES
                  else vec.defaults)
        args[key][rows] = invalid_rows(vec, center, rng, N_INVALID)


def sample(plant, spec, lib, rng) -> list[np.ndarray]:
    """The arguments of ``spec`` (batch rows, in ``spec.args`` order); see the module doc."""
    form = formulas(plant)
    args, model = _base_args(plant, spec, form, rng)
    ctx = Context(plant, form, rng, args, model)
    c = controller_of(spec.name)
    for mod in (_refinement("controller", c.name) if c else None,
                _refinement("reference", spec.args[1]) if spec.args[0] == "t" else None):
        if mod is not None:
            mod.refine(ctx)
    if "umax" in spec.args:
        n = len(args["plant"])
        args["umax"] = _limit_around(rng, _unlimited_u(lib, spec, args, "umax",
                                                       np.full((n, 1), np.inf)))[:, None]
    if "limits" in spec.args:
        args["limits"] = _limits(plant, form, lib, spec, args, rng)
    _invalidate(plant, args, spec, rng)
    return [args[k] for k in spec.args]


def expected_status(plant, name, args, outputs) -> np.ndarray:
    """The status the C must return at each row, from the contract and the declarations."""
    form = formulas(plant)
    keys, checks = contract(plant)[name]
    kinds = arg_kinds(plant)
    A = dict(zip(keys, args))
    st = np.zeros(len(args[0]), dtype=int)

    def reject(mask, code):
        st[(st == OK) & mask] = code

    finite = [np.all(np.isfinite(a), axis=1) for k, a in A.items() if k not in MAY_BE_INFINITE]
    reject(~np.all(finite, axis=0), NONFINITE)
    for k, a in A.items():
        if validated(k):
            reject(~kinds[k].vector.admissible(a), PARAM)
    x = args[0][:, :plant.n]
    lv, lim = limits_vector(plant), A.get("limits")
    thr = {"gap": form.gap_min, "low_gain": form.p_min} if lim is None else {
        "gap": lim[:, lv.index("gap_min")], "low_gain": lim[:, lv.index("p_min")],
        "min_current": lim[:, lv.index("i_min")]}
    with np.errstate(all="ignore"):
        for rule in checks:
            if rule == "gap":
                ok = np.abs(form.gap(x)) >= thr["gap"]
            elif rule == "min_current":
                ok = np.abs(x[:, -1]) >= thr["min_current"]
            elif rule == "low_gain":
                ok = np.abs(form.p(x, A.get("plant_ctrl", A.get("plant")))) >= thr["low_gain"]
            else:
                ok = form.radicand(x, A["plant"]) >= 0
            reject(~ok, REJECTS[rule])
    reject(~np.all([np.isfinite(o) for o in outputs], axis=0), OVERFLOW)
    return st


def expected_rejections(plant, name) -> set[int]:
    """The rejection classes a sample of ``name`` contains on purpose."""
    keys, checks = contract(plant)[name]
    return {REJECTS[c] for c in checks} | ({PARAM} if any(validated(k) for k in keys) else set())


def lambdified(spec, env) -> list[np.ndarray]:
    """Every output and aux value of ``spec`` at the points ``env`` (lambdify, NumPy)."""
    syms = list(env)
    vals = [env[s] for s in syms]
    n = len(vals[0])
    out = []
    with np.errstate(all="ignore"):
        for _, e in spec.outputs + spec.aux:
            f = sp.lambdify(syms, e, modules="numpy")
            out.append(np.broadcast_to(np.asarray(f(*vals), dtype=float), (n,)))
    return out


def run(lib, plant, spec, rng) -> dict:
    """One function's sample, its C outputs and statuses, SymPy's values and the expected
    statuses."""
    args = sample(plant, spec, lib, rng)
    out, status = lib.batch(spec.name, *args, check=False, fill=SENTINEL)
    py = lambdified(spec, sympy_env(spec, args))
    return dict(args=args, out=out, status=status, py=py,
                expected=expected_status(plant, spec.name, args, py))
