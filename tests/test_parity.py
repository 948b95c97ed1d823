"""The generated C of every plant against its derivation: statuses and values.

For every registered plant and every function of its library (``contract.py``, per
family), a sample of >= 12,000 points from the declarations (``parity/``: regular points,
points near and on the singular set, low currents, constraint boundaries, inadmissible
parameters, limits around each point's own gap, p, current and voltage) goes through the
``*_batch`` entry point.  The statuses must be exactly the oracle's
(:func:`parity.expected_status`: the contract's checks in order, the declared constraints
through lambdify, the hand formulas of gap, p and the radicand); on the accepted points
(>= 6,000 per function) every output must equal its SymPy expression lambdified with NumPy
within ``PARITY_RTOL`` of the rounding scale (``tolerances.py``).  A controller or plant
is covered the moment it is declared.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from contract import LOW_GAIN, OK, OVERFLOW, contract
from parity import SENTINEL, expected_rejections, run
from parity.draws import regular_states
from parity.formulas import _declared, formulas
from sampling import flat_F
from tolerances import PARITY_RTOL, assert_close, relative_error, rounding_scale, sympy_env

from maglev_sym import controllers
from maglev_sym.codegen.functions import function_specs
from maglev_sym.codegen.kinds import limits_vector
from maglev_sym.paper import names
from maglev_sym.plants import plants
from maglev_sym.runtime.bindings import load_library

PLANTS = list(plants().values())
CASES = [(p.name, f) for p in PLANTS for f in contract(p)]
IDS = [f"{plants()[p].prefix}{f}" for p, f in CASES]
MIN_ACCEPTED = 6000


class _Runs:
    """The parity run of each (plant, function), computed on first use."""

    def __init__(self, rng_factory):
        self.rng_factory, self.done = rng_factory, {}
        self.libs = {p.name: load_library(plant=p) for p in PLANTS}
        self.specs = {p.name: {s.name: s for s in function_specs(p)} for p in PLANTS}

    def __call__(self, plant, name):
        if (plant, name) not in self.done:
            rng = self.rng_factory(1000 + CASES.index((plant, name)))
            self.done[plant, name] = run(self.libs[plant], plants()[plant],
                                         self.specs[plant][name], rng)
        return self.done[plant, name]


@pytest.fixture(scope="module")
def runs(rng_factory):
    return _Runs(rng_factory)


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_c_rejects_exactly_the_points_python_rules_reject(runs, plant, name):
    r = runs(plant, name)
    st, exp = r["status"], r["expected"]
    bad = np.flatnonzero(st != exp)
    if bad.size:
        i = bad[0]
        pytest.fail(f"{name}: {bad.size} status mismatches; first at point {i}: C {st[i]}, "
                    f"expected {exp[i]}, inputs {[a[i].tolist() for a in r['args']]}")
    assert (st == OK).sum() >= MIN_ACCEPTED, f"{name}: only {(st == OK).sum()} accepted points"
    # every rejection class the samples are built to contain does occur (an overflow may,
    # where SymPy's value is not finite either)
    assert set(np.unique(st)) - {OK, OVERFLOW} == expected_rejections(plants()[plant], name)
    assert np.all(r["out"][st != OK] == SENTINEL)  # rejected rows are untouched


@pytest.mark.parametrize("plant,name", CASES, ids=IDS)
def test_parity_c_vs_sympy(runs, plant, name):
    """|C - SymPy| <= PARITY_RTOL * max(|SymPy|, rounding scale) on every accepted point."""
    r = runs(plant, name)
    spec = runs.specs[plant][name]
    ok = r["status"] == OK
    assert ok.sum() >= MIN_ACCEPTED
    env = sympy_env(spec, r["args"], ok)
    memo = {}
    for j, (oname, expr) in enumerate(spec.outputs):
        s = r["py"][j][ok]
        value, m = rounding_scale(expr, env, memo)
        # the rounding-scale evaluator agrees with lambdify (else its scale means nothing)
        assert_close(value, s, m, what=f"{name}.{oname} evaluator vs lambdify")
        assert_close(r["out"][ok, j], s, m, what=f"{name}.{oname} C vs SymPy")


def test_parity_points_reach_the_special_regions(runs):
    """The beam's samples contain the regions they are built for (parity/controller/)."""
    r = runs("beam_balance", "nested_lyapunov")  # corners of (16), both sides
    ok = r["status"] == OK
    q = r["out"][ok, :3]
    K, alpha, beta = r["args"][3][ok, :3].T
    s = q[:, 1] + np.clip(q[:, 0], -beta, beta)
    near_inner = np.abs(np.abs(q[:, 0]) / beta - 1) < 1e-6
    near_outer = np.abs(np.abs(s) / (alpha * K) - 1) < 1e-6
    assert (near_inner & near_outer).sum() >= 300
    assert ((np.abs(q[:, 0]) > beta) & near_inner).sum() >= 100
    assert ((np.abs(q[:, 0]) < beta) & near_inner).sum() >= 100
    r = runs("beam_balance", "sliding_surface")  # |sigma| tiny, its sign decided
    ok = r["status"] == OK
    sig = r["out"][ok, 0]
    x, ref, plant, gains = (a[ok] for a in r["args"])
    e = flat_F(x, plant) - ref[:, :3]
    sig_hand = e[:, 2] + gains[:, 2] * e[:, 1] + gains[:, 1] * e[:, 0]
    tiny = np.abs(sig_hand) < 2e-3
    assert tiny.sum() >= 3000
    assert np.all(np.sign(sig[tiny]) == np.sign(sig_hand[tiny])) and np.all(sig[tiny] != 0)
    r = runs("beam_balance", "sliding_bl_surface")  # both sides of the boundary layer
    ratio = r["out"][r["status"] == OK, 0] / r["args"][3][r["status"] == OK, 1]
    edge = np.abs(np.abs(ratio) - 1) < 1e-3
    assert ((np.abs(ratio) > 1) & edge).sum() > 300 and ((np.abs(ratio) < 1) & edge).sum() > 300
    for plant in plants():  # near the singular set, and small currents
        for name in ("plant_rhs", "nested", "sliding", "h_p"):
            r = runs(plant, name)
            ok = r["status"] == OK
            gap = np.abs(formulas(plants()[plant]).gap(r["args"][0][ok]))
            thr = formulas(plants()[plant]).gap_min
            assert (gap < 1e3 * thr).sum() >= 1000 and (gap < 20 * thr).sum() >= 50, name
        r = runs(plant, "nested")
        assert (r["status"] == LOW_GAIN).sum() >= 50


def _limit(plant, spec, args):
    """The voltage limit of each row: the umax argument, or the limits' u_max."""
    if "limits" in spec.args:
        return args[-1][:, limits_vector(plants()[plant]).index("u_max")]
    return args[spec.args.index("umax")][:, 0]


def _clipped(r, spec, limit):
    """Accepted rows, and those of them with a finite limit where |u| is the limit."""
    ok = r["status"] == OK
    u = r["out"][:, [n for n, _ in spec.outputs].index("u")]
    return ok, ok & np.isfinite(limit) & (np.abs(u) == limit)


LIMITED = [(p, f) for p, f in CASES if {"umax", "limits"} & set(contract(plants()[p])[f][0])]


@pytest.mark.parametrize("plant,name", LIMITED, ids=[f"{plants()[p].prefix}{f}" for p, f in LIMITED])
def test_the_limit_samples_clip_about_half_of_the_limited_points(runs, plant, name):
    """Kills a sampler that never (or always) clips (the voltage limit's two branches), and
    one that never lets the current bound i_min alone reject a point."""
    r = runs(plant, name)
    spec = runs.specs[plant][name]
    limit = _limit(plant, spec, r["args"])
    ok, clipped = _clipped(r, spec, limit)
    assert 0.3 < clipped.sum() / (ok & np.isfinite(limit)).sum() < 0.7
    if "limits" in spec.args:
        i_min = r["args"][-1][:, limits_vector(plants()[plant]).index("i_min")]
        current = np.abs(r["args"][0][:, plants()[plant].n - 1])
        assert ((r["status"] == LOW_GAIN) & (current < i_min)).sum() > 100


@pytest.mark.parametrize("name", ["nested_integral", "super_twisting"])
def test_anti_windup_where_the_sample_clips(runs, name):
    """The stateful controllers' conditional integration: z' = 0 while |u| is clipped."""
    r = runs("beam_balance", name)
    spec = runs.specs["beam_balance"][name]
    ok, clipped = _clipped(r, spec, _limit("beam_balance", spec, r["args"]))
    assert clipped.sum() > 1000
    assert np.all(r["out"][clipped, 0] == 0.0)
    if name == "super_twisting":  # else z' = -k2 sign(sigma)
        free = ok & ~clipped
        assert np.all(np.abs(r["out"][free, 0]) == r["args"][3][free, 1])


@pytest.mark.parametrize("plant", [p.name for p in PLANTS])
def test_hand_formulas_agree_with_the_declarations(plant, rng):
    """The oracle's hand formulas (parity/plant/) are the declared gap and the derived
    p, F and W, at regular points (a plant without hand formulas uses those)."""
    pl = plants()[plant]
    hand, decl = formulas(pl), _declared(pl)
    x = regular_states(pl, rng, 2000)
    P = pl.params.sample(rng, 2000)
    for what in ("gap", "p", "flat"):
        args = (x,) if what == "gap" else (x, P)
        a, b = getattr(hand, what)(*args), getattr(decl, what)(*args)
        assert np.all(relative_error(a, b, np.abs(b).max(axis=0)) < 1e-12), what
    # the radicands may differ by a positive factor: the same sign on F(x) and on F(x)
    # with the magnetic term reflected (no real current)
    F, z = hand.flat(x, P), x.copy()
    z[:, -1] = 0.0
    G = F.copy()
    G[:, -1] = 2 * hand.flat(z, P)[:, -1] - F[:, -1]
    for pts, sign in ((F, 1), (G, -1)):
        assert np.all(np.sign(hand.radicand(pts, P)) == sign)
        assert np.all(np.sign(decl.radicand(pts, P)) == sign)
    assert (hand.gap_min, hand.p_min) == (pl.gap_threshold.value, pl.p_threshold.value)


def test_parity_criterion_detects_small_error(lib, specs, runs):
    """The tolerance is not vacuous: a controller off by a relative 1e-9 is flagged at
    the Lyapunov derivative V3' (whose scale is set by the cancellation h + p u), and
    the unperturbed closed loop, assembled here from the controller and the plant, is not."""
    ctrl = names.nested_saturation()
    q = ctrl["q"]

    def v3dot(delta):
        Fdot = names.closed_loop_flat_derivative(ctrl["u"] * (1 + delta))
        return q[2] * names.scaled_coordinates(Fdot - controllers.REF[1:4, 0])[2]

    spec = specs["nested_lyapunov"]
    r = runs("beam_balance", "nested_lyapunov")
    ok = np.flatnonzero(r["status"] == OK)[:3000]
    env = sympy_env(spec, r["args"], ok)
    j = [n for n, _ in spec.outputs].index("V3dot")
    for delta, should_fail in ((0, False), (sp.Float(1e-9), True)):
        expr = v3dot(delta)
        s = sp.lambdify(list(env), expr, modules="numpy")(*env.values())
        _, m = rounding_scale(expr, env)
        frac = np.mean(relative_error(r["out"][ok, j], s, m) > PARITY_RTOL)
        assert (frac > 0.9) if should_fail else (frac == 0), frac
