"""The continuous-time stages in the regular form: the current read as k = x_n / G.

One job: derive, for every registered controller, the fused RK4 stage of the
continuous-time simulator in the coordinates ``(x1, ..., k)``, ``k = x_n / G`` (G the
plant's gap function; maglev_sym/crossing.py), with G cancelled symbolically, so that a
crossing of the zero gap (current and gap vanishing together) is a regular point of the
integrated vector field and its result converges as dt shrinks.

With the controller's law ``u = (w - h_c) / p_c`` (``w`` found by calling the law with
symbolic h, p) and ``x_n' = A(x) + B u``:

* ``u = (G w - G h_c) / (p_c G)``: ``G h_c`` and ``p_c G`` are regular (p_c G is
  proportional to k: the zero current is k = 0);
* ``k' = B w / (p_c G) + D + (B (clip(u) - u) + S) inv_G`` with D the regular part of
  the drift ``-B h_c / (p_c G) + (A - k G' x1') / G``, S / G its part that still divides
  by G (zero when the controller's inductance is the plant's), ``clip(u) - u`` zero
  unless the voltage is clipped, and ``inv_G = G / max(|G|, G_MIN)^2`` (1 / G wherever
  the loop lets it matter: nothing divides by zero, no FP flag);
* the low-gain check is made on ``p_reg = p_c G / max(|G|, G_MIN)`` (``|p|`` itself where
  ``|G| >= G_MIN``).

The aux outputs: ``gap`` (G, written first: the loop logs the current k G), ``p``
(p_reg, the kernel's one guard), ``excess`` (clip(u) - u) and ``gap_l`` (a flag, 1 if the
crossing is singular: L_c != L, a law that is not linearizing (LQR), a plant that cannot
cross G = 0; absent from a nominal linearizing stage).  The loop stops with zero_air_gap
on a singular crossing at or over the gap, and on a clipped voltage at |G| < G_MIN
(:mod:`.checks`, :mod:`.loop`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import NamedTuple

import sympy as sp

from ...controllers import controllers
from ...controllers.base import ControlLaw
from ...symbolic.flatness import derive
from ..function_spec import FunctionSpec, clip
from ..kinds import U_MAX, ctrl_plant_symbols, state_key
from ..sympy_fast import rename, substitute

__all__ = ["MODELS", "regular_stage", "exact_l_pairs", "select_model", "divides_by", "l_condition"]


def divides_by(expr: sp.Expr, G: sp.Expr) -> bool:
    """True if any subexpression of ``expr`` is a negative power of ``G``."""
    return any(isinstance(a, sp.Pow) and a.base == G and a.exp.is_negative
               for a in sp.preorder_traversal(expr))


def _split(expr: sp.Expr, G: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``expr`` expanded, as (the terms free of 1/G, the terms dividing by G)."""
    reg, sing = [], []
    for t in sp.Add.make_args(sp.expand(expr)):
        (sing if divides_by(t, G) else reg).append(t)
    return sp.Add(*reg), sp.Add(*sing)


def _collect(expr: sp.Expr, params: set) -> sp.Expr:
    """``expr`` expanded, its terms with the same non-parameter factors summed into one
    (the parameter-only coefficient a sum: computed once per run, one product per
    stage; ``R_c k / L - R k / L`` is ``(R_c - R) / L * k``)."""
    coeff: dict = {}
    for t in sp.Add.make_args(sp.expand(expr)):
        par, var = [], []
        for f in sp.Mul.make_args(t):
            (par if f.free_symbols <= params else var).append(f)
        key = sp.Mul(*var)
        coeff[key] = coeff.get(key, sp.S.Zero) + sp.Mul(*par)
    return sp.Add(*[sp.factor(c) * v for v, c in coeff.items()])


def _over(num: sp.Expr, den: sp.Expr) -> sp.Expr:
    """``num / den`` unevaluated: a Piecewise denominator stays one (SymPy would move the
    division into its branches, and the C evaluates both: 1 / G at G = 0)."""
    return sp.Mul(num, sp.Pow(den, -1, evaluate=False), evaluate=False)


def l_condition(plant, S: sp.Expr):
    """The parameter pairs (controller's, plant's) whose equality makes ``S`` vanish.

    Returns the list of pairs of the smallest such set found among single parameters
    (the inductance on both plants), or None if no single equality does it.
    """
    for s, c in zip(plant.params.symbols, ctrl_plant_symbols(plant)):
        if S.has(c) and sp.expand(S.xreplace({c: s})) == 0:
            return [(c, s)]
    return None


#: the stage variants: the controller's own model, its model equal to the plant (one set
#: of symbols), and its own model with the parameters of :func:`exact_l_pairs` (the
#: inductance) equal to the plant's: the crossing regular, the mismatch term gone
MODELS = ("general", "nominal", "exact_l")


def regular_stage(plant, controller_name: str, model: str) -> FunctionSpec:
    """The fused continuous-time stage of a controller in ``(x1, ..., k)``.

    Parameters
    ----------
    plant : Plant
        The plant (its gap must depend on x1 only, x_n' must be affine in u).
    controller_name : str
        A registered controller.
    model : {"general", "nominal", "exact_l"}
        ``"nominal"``: the controller's model is the simulated plant (one set of symbols;
        every 1/G cancels).  ``"general"``: the controller's own parameters; the term that
        still divides by G is kept behind ``gap_l``.  ``"exact_l"``: the controller's own
        parameters except those of :func:`exact_l_pairs`, which are the plant's (the loop
        runs it when they are equal: the term vanishes, no ``gap_l``); ValueError where
        that variant does not exist.

    Returns
    -------
    FunctionSpec
        ``stage_<name>`` with the arguments of the x-form stage, the outputs (x', with k'
        for the current, then z', then the clipped u) and the aux ``gap``, ``p`` (the
        regularised gain), ``excess`` and ``gap_l`` (general only).
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, not {model!r}")
    return _stage(plant, controller_name, model)[0]


def exact_l_pairs(plant, controller_name: str):
    """The (controller's, plant's) parameter symbols whose equality makes the crossing of
    ``controller_name``'s general stage regular (its mismatch term, divided by G, zero):
    the inductance on both plants.

    Returns
    -------
    list of tuple or None
        The pairs, or None where the ``"exact_l"`` stage does not exist: a law that is not
        linearizing (the LQR), a plant that cannot cross G = 0, no such term.
    """
    return _stage(plant, controller_name, "general")[1]


def select_model(plant, controller_name: str, plant_sim, plant_ctrl) -> str:
    """The stage variant a run uses (the generated ``simulate`` makes the same choice, once
    per run): ``"nominal"`` if every controller's model parameter equals the plant's,
    else ``"exact_l"`` if the :func:`exact_l_pairs` ones do, else ``"general"``.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller_name : str
        A registered controller.
    plant_sim, plant_ctrl : sequence of float
        The simulated plant's parameters and the controller's model of them.

    Returns
    -------
    str
        One of :data:`MODELS`.
    """
    def same(a, b):  # as the C's same(): NaN compares equal (its run stops on the status)
        return not (a < b or a > b)

    n = len(plant.params.symbols)
    if len(plant_sim) != n or len(plant_ctrl) != n:
        raise ValueError(f"{plant.name}: plant_sim and plant_ctrl need {n} values each, got "
                         f"{len(plant_sim)} and {len(plant_ctrl)}")
    if all(same(a, b) for a, b in zip(plant_sim, plant_ctrl)):
        return "nominal"
    syms = list(plant.params.symbols)
    pairs = exact_l_pairs(plant, controller_name)
    if pairs and all(same(plant_sim[syms.index(s)], plant_ctrl[syms.index(s)])
                     for _, s in pairs):
        return "exact_l"
    return "general"


class _Frame(NamedTuple):
    """What both branches of :func:`_stage` use: the current ``xn`` (read as k), x1, the
    gap G, x_n' = A + B u, the vector field f, ``inv_G``, ``K`` (an expression on the
    controller's model parameters with the current as k G) and the derivation ``d``."""

    xn: sp.Expr
    x1: sp.Expr
    G: sp.Expr
    A: sp.Expr
    B: sp.Expr
    f: list
    inv_G: sp.Expr
    K: Callable
    d: object


def _not_linearizing(fr: _Frame, c):
    """The LQR branch: u(x) does not vanish with G, the crossing is a true singularity:
    k' = (B clip(u) + A - k G' x1') / G behind the gap check.

    Returns (law, p G, u, gap_l, excess, k')."""
    kmap = {fr.xn: fr.xn * fr.G}
    law = c.derive(fr.d)
    pG = sp.cancel(fr.K(law.p) * fr.G)
    u_k = fr.K(law.u)
    kdot = (fr.B * clip(u_k) + sp.expand(fr.A.xreplace(kmap))
            - fr.xn * sp.diff(fr.G, fr.x1) * fr.f[0]) * fr.inv_G
    return law, pG, u_k, sp.S.One, sp.S.Zero, kdot


def _linearizing(plant, fr: _Frame, c, w, model: str):
    """The branch of a law u = (w - h_c) / p_c: G cancelled in u and k' (module docstring).

    Returns (p G, u, gap_l, excess, k', the :func:`l_condition` pairs or None)."""
    xn, G, B, K, d = fr.xn, fr.G, fr.B, fr.K, fr.d
    drift = fr.A.xreplace({xn: xn * G}) / G - xn * sp.diff(G, fr.x1) * fr.f[0] / G
    w_k = K(w)
    pG = sp.cancel(K(d.p_state) * G)
    Gh = sp.expand(sp.cancel(K(d.h_state) * G))
    # one node, shared (unevaluated) by u, its clip, the test of the clip and k'
    u_k = sp.Mul(G * w_k - Gh, sp.Pow(pG, -1), evaluate=False)
    reg, sing = _split(-B * sp.expand(K(d.h_state)) / pG + drift, G)
    params = set(plant.params.symbols) | set(ctrl_plant_symbols(plant))
    reg, S = _collect(reg, params), _collect(sing * G, params)
    for e in (w_k, Gh, pG, reg, S):
        if divides_by(e, G):
            raise ValueError(f"{c.name}: G did not cancel in {e}")
    if model != "general" and S != 0:
        raise ValueError(f"{c.name}: the {model} drift still divides by G: {S} / G")
    # the terms over k (B w / (p G) and the drift's) share one division by k
    over_k = sp.Add(*[t for t in sp.Add.make_args(reg) if divides_by(t, xn)])
    num_k = B * sp.cancel(xn / pG) * w_k + sp.expand(over_k * xn)
    kdot = _over(num_k, xn) + (reg - over_k)
    singular, gap_l, pairs = sp.S.Zero, None, None
    if S != 0:
        pairs = l_condition(plant, S)
        # 1 iff L_c != L (else S = 0): a parameter-only flag, computed once per run
        gap_l = (sp.Piecewise((1, sp.Abs(pairs[0][0] - pairs[0][1]) > 0), (0, True))
                 if pairs else sp.S.One)
        singular = S
    # clip(u) - u: 0 exactly while the voltage is not clipped; nonzero at |G| < G_MIN,
    # the loop stops (zero_air_gap), so inv_G is 1 / G wherever it is used
    excess = sp.Add(clip(u_k), sp.Mul(-1, u_k, evaluate=False), evaluate=False)
    # one product by 1 / G for the clip's excess and the mismatch term
    kdot += (B * excess + singular) * fr.inv_G
    return pG, u_k, gap_l, excess, kdot, pairs


def _frame(plant, controller_name: str, model: str) -> _Frame:
    """The :class:`_Frame` of a stage (ValueError where the regular form does not apply)."""
    exact = set()
    if model == "exact_l":
        pairs = exact_l_pairs(plant, controller_name)
        if not pairs:
            raise ValueError(f"{plant.name}/{controller_name}: no exact_l stage (its "
                             "crossing is regular only with the nominal model, or never)")
        exact = {s for _, s in pairs}
    xs, ic = plant.state_symbols, plant.current_index
    xn, x1, G = xs[ic], xs[0], plant.gap
    if not G.free_symbols <= {x1} | set(plant.params.symbols):
        raise ValueError(f"{plant.name}: the gap must depend on x1 only")
    # the controller's model parameters: its own (but the exact_l ones), or the plant's
    cp = {} if model == "nominal" else {
        s: cs for s, cs in zip(plant.params.symbols, ctrl_plant_symbols(plant))
        if s not in exact}
    kmap = {xn: xn * G}

    def K(e):  # on the controller's model parameters, the current as k G
        return substitute(rename(e, cp) if cp else e, kmap)

    f = plant.vector_field()
    B = sp.diff(f[ic], plant.u)
    A = f[ic].subs(plant.u, 0)
    if B.has(plant.u) or B.has(xn):
        raise ValueError(f"{plant.name}: x_n' must be affine in u with a gain free of x_n")
    Gm = sp.Max(sp.Abs(G), sp.Float(plant.gap_threshold.value))
    inv_G = G / Gm**2  # 1 / G where |G| >= G_MIN (the guards make sure it is used there only)
    return _Frame(xn, x1, G, A, B, f, inv_G, K, derive(plant))


@cache
def _stage(plant, controller_name: str, model: str):
    """(the stage of :func:`regular_stage`, the :func:`exact_l_pairs` of a general one)."""
    fr = _frame(plant, controller_name, model)
    c = controllers()[controller_name]
    ic, G = plant.current_index, fr.G
    H, P, Us = sp.Dummy("h", real=True), sp.Dummy("p", real=True), sp.Dummy("u", real=True)
    law = c.derive(fr.d, H, P)
    w = law.u * P + H
    pairs = None
    if w.has(H) or w.has(P):
        law, pG, u_k, gap_l, excess, kdot = _not_linearizing(fr, c)
    else:
        pG, u_k, gap_l, excess, kdot, pairs = _linearizing(plant, fr, c, w, model)
    u_c = clip(u_k)
    kmap = {fr.xn: fr.xn * G}
    xdot = [sp.expand(fr.f[i].xreplace(kmap)) if i != ic else kdot for i in range(plant.n)]
    for i, e in enumerate(xdot):
        if i != ic and divides_by(e, G):
            raise ValueError(f"{plant.name}: x{i + 1}' divides by G in k")
    zdot = []
    if c.states:
        parts = {n: fr.K(v) for n, v in law.parts.items()}
        zd = c.dynamics(fr.d, ControlLaw(u=Us, p=P, parts=parts), clip(Us), U_MAX)
        with sp.evaluate(False):
            zdot = [(f"{z.name}dot", e.xreplace({Us: u_k})) for z, e in zip(c.states, zd)]
    if not plant.gap_crossable:
        gap_l = sp.S.One  # the plant cannot cross G = 0 (the ball): stop on the gap
        pairs = None
    # gap_l last (absent from a nominal linearizing stage: the loop's o[] keeps its 0)
    Gm = sp.Max(sp.Abs(G), sp.Float(plant.gap_threshold.value))
    aux = [("gap", G), ("p", pG / Gm), ("excess", excess)]
    if gap_l is not None:
        aux.append(("gap_l", gap_l))
    outs = [(f"xdot{i + 1}", e) for i, e in enumerate(xdot)] + zdot + [("u", u_c)]
    spec = FunctionSpec(f"stage_{c.name}", f"One closed-loop RK4 stage of {c.title} in "
                        "(x1, ..., k = x_n / G) (the regular form).",
                        [state_key(c), "ref", "plant", "plant_ctrl", c.name, "umax"],
                        outs, aux=aux, checks=[], plant=plant)
    return spec, (pairs if model == "general" else None)
