"""Split a kernel into its parameter-only part and its per-call part.

One job: CasADi's ``extract_parametric`` splits each simulator kernel into a part that
depends on the parameters only (evaluated once per run) and the per-stage part, after
grouping the parameter-only factors and terms (:func:`group_parameters`) so that they
are hoisted too; a *nominal* variant of a fused stage, built with one set of plant
symbols, lets CSE merge the terms the controller's model and the simulated plant share.
Used by :mod:`.kernels` (the stages) and :mod:`.refs` (the references).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..sympy_to_casadi import to_casadi

__all__ = ["SplitKernel", "split_kernel", "group_parameters", "split_function", "is_varying"]

#: argument kinds that change along a run (the rest are constant parameters); ``umax``
#: stays a kernel argument (its sign is a branch condition of the kernel)
_VARYING = ("x", "ref", "t")
_KEPT = ("umax",)


def is_varying(key: str) -> bool:
    """True for the kinds that change along a run (``xa_<name>``: a controller's (x, z))."""
    return key in _VARYING or key.startswith("xa_")


@dataclass(frozen=True)
class SplitKernel:
    """A FunctionSpec split into its parameter-only part and its per-call part.

    ``pre(params...) -> q`` is evaluated once per run; ``run(varying..., kept..., q)``
    at every call.  ``params``, ``varying`` and ``kept`` are argument kind keys.
    """

    pre: ca.Function
    run: ca.Function
    params: tuple
    varying: tuple
    kept: tuple
    nq: int


def split_kernel(spec, nominal: bool = False) -> SplitKernel:
    """Split the kernel of ``spec`` with ``casadi.extract_parametric``.

    Parameters
    ----------
    spec : FunctionSpec
        A fused stage or a reference.
    nominal : bool, optional
        Fused stages only: substitute the simulated plant's parameters for the
        controller's model parameters first, so that CSE merges their common terms.

    Returns
    -------
    SplitKernel
        The parameter-only part and the per-call part.
    """
    params = [a for a in spec.args if not is_varying(a) and a not in _KEPT]
    if nominal:
        params.remove("plant_ctrl")
    out, ins, gsyms, gdefs = _grouped_kernel(spec, nominal)
    # merge the structurally equal subexpressions (the plant's and the controller's model
    # terms of a nominal stage) first, so that each parameter-only part is extracted once
    out = ca.cse(out)
    e, syms, pexprs = ca.extract_parametric(
        out, ca.vertcat(*[ins[a] for a in params], *gsyms), {"extract_trivial": True})
    q = ca.SX.sym("q", len(syms))
    e = ca.substitute(e, ca.vertcat(*syms), q)
    pexprs = ca.vertcat(*pexprs)
    if gsyms:
        pexprs = ca.substitute(pexprs, ca.vertcat(*gsyms), ca.vertcat(*gdefs))
    varying = tuple(a for a in spec.args if is_varying(a))
    kept = tuple(a for a in spec.args if a in _KEPT)
    pre = ca.Function("pre", [ins[a] for a in params], [ca.cse(pexprs)])
    run = ca.Function("run", [ins[a] for a in varying + kept] + [q], [ca.cse(e)])
    return SplitKernel(pre, run, tuple(params), varying, kept, len(syms))


def group_parameters(exprs, params, sub=None) -> tuple[list, dict]:
    """Rewrite ``exprs`` so that the parameter-only factors of every product, and the
    parameter-only terms of every sum, form one subexpression.

    ``extract_parametric`` can hoist only whole parameter-only subtrees: in
    ``Ce x3^2 / (J l^2 sin^2 x1)`` (a product of five factors) there is none larger than
    one symbol, so the run-time part would multiply and divide by each parameter.
    Grouped, the product is ``g x3^2 / sin^2 x1`` with ``g = Ce / (J l^2)`` evaluated
    once per run; a division by a parameter becomes a multiplication by its reciprocal.
    The groups change the order of the floating-point operations (not the values of the
    expressions), so results differ from the ungrouped kernels in the last bits.

    Parameters
    ----------
    exprs : list of sympy.Expr
        The kernel's outputs.
    params : set of sympy.Symbol
        The symbols that are constant along a run.
    sub : dict, optional
        Symbols to replace first (the nominal stage: the controller's model parameters by
        the plant's), so that equal groups of both are one.

    Returns
    -------
    exprs : list of sympy.Expr
        The outputs with each group replaced by a fresh symbol (the other nodes rebuilt
        unevaluated: the structure is the original's).
    groups : dict
        Each group's symbol -> its definition (parameter-only; may use earlier groups), in
        the order of creation.
    """
    g = _Grouper(params, sub or {})
    return [g.rewrite(e)[0] for e in exprs], g.groups


class _Grouper:
    """The state of :func:`group_parameters`: the groups made so far and a memo."""

    def __init__(self, params, sub: dict):
        self.sub = sub
        self.known = set(params) | set(sub.values())
        self.groups: dict = {}
        self.by_def: dict = {}
        self.memo: dict = {}

    def group(self, defn):
        """The symbol of the group ``defn`` (made on first use)."""
        if defn.is_Number or defn.is_Symbol:
            return defn
        g = self.by_def.get(defn)
        if g is None:
            g = self.by_def[defn] = sp.Dummy(f"g{len(self.groups)}")
            self.groups[g] = defn
            self.known.add(g)
        return g

    def rewrite(self, e):
        """(rewritten e, whether it is constant along a run)"""
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        if not e.args:
            e = self.sub.get(e, e)
            out = (e, e.is_Number or e in self.known or not e.free_symbols)
        else:
            parts = [self.rewrite(a) for a in e.args]
            if all(c for _, c in parts):
                out = (e.xreplace(self.sub) if self.sub else e, True)  # parameter-only: whole
            elif isinstance(e, (sp.Mul, sp.Add)):
                out = (self._sum_or_product(e, parts), False)
            else:
                args = [a for a, _ in parts]
                out = (e if all(a is b for a, b in zip(args, e.args)) else
                       _rebuild(e, args), False)
        self.memo[e] = out
        return out

    def _sum_or_product(self, e, parts):
        """A Mul or Add with its parameter-only arguments grouped into one."""
        par = [a for a, c in parts if c]
        var = [a for a, c in parts if not c]
        single_reciprocal = (len(par) == 1 and isinstance(e, sp.Mul) and
                             par[0].is_Pow and par[0].exp.is_negative)
        # a parameter-only flag (a Piecewise, e.g. L_c = L of the regular stage) is a group
        # of its own: the stage multiplies by it, it compares nothing
        flag = len(par) == 1 and isinstance(par[0], sp.Piecewise)
        if len(par) >= 2 or single_reciprocal or flag:
            var = [self.group(e.func(*par))] + var
        elif par:
            var = par + var
        return e.func(*var, evaluate=False) if len(var) > 1 else var[0]


def _rebuild(e, args):
    """``e.func(*args)`` unevaluated where the class allows it (a Piecewise's
    ``ExprCondPair``, e.g. of a conditional integrator, takes no ``evaluate``)."""
    try:
        return e.func(*args, evaluate=False)
    except TypeError:
        return e.func(*args)


def _grouped_kernel(spec, nominal: bool):
    """The SX outputs of ``spec`` with its parameters grouped (:func:`group_parameters`)
    and the SX input of each argument kind (``nominal``: the controller's model
    parameters replaced by the simulated plant's, before grouping)."""
    ins, symbols = {}, {}
    for key, kind in zip(spec.args, spec.arg_kinds()):
        v = ins[key] = ca.SX.sym(kind.name, len(kind.symbols))
        for i, sym in enumerate(kind.symbols):
            symbols[sym] = v[i]
    sub = (dict(zip(spec.kinds["plant_ctrl"].symbols, spec.kinds["plant"].symbols))
           if nominal else None)
    params = {sym for key, kind in zip(spec.args, spec.arg_kinds())
              if not is_varying(key) and key not in _KEPT for sym in kind.symbols}
    exprs, groups = group_parameters(spec.all_exprs(), params, sub)
    # each group is a symbol of its own in the per-stage part (CasADi would fold
    # x * (1/y) back into x / y), and its definition in the parameter-only part
    defs, opaque, dmemo = dict(symbols), dict(symbols), {}
    gsyms, gdefs = [], []
    for g, defn in groups.items():
        defs[g] = to_casadi(defn, defs, dmemo)
        opaque[g] = ca.SX.sym(f"g{len(gsyms)}")
        gsyms.append(opaque[g])
        gdefs.append(defs[g])
    out = ca.vertcat(*[to_casadi(e, opaque, {}) for e in exprs])
    return out, ins, gsyms, gdefs


def split_function(out, varying, pins, pkeys, vkeys) -> SplitKernel:
    """Split an SX expression ``out`` of the SX symbols ``varying`` and the parameter
    vectors ``pins`` (argument kind keys ``pkeys``); ``vkeys`` names the varying inputs.

    Returns
    -------
    SplitKernel
        ``pre(pins...) -> q`` once per run and ``run(varying..., q)`` at every call.
    """
    e, syms, pexprs = ca.extract_parametric(out, ca.vertcat(*pins), {"extract_trivial": True})
    q = ca.SX.sym("q", len(syms))
    e = ca.substitute(e, ca.vertcat(*syms), q)
    pre = ca.Function("pre", pins, [ca.cse(ca.vertcat(*pexprs))])
    run = ca.Function("run", [*varying, q], [ca.cse(e)])
    return SplitKernel(pre, run, tuple(pkeys), tuple(vkeys), (), len(syms))
