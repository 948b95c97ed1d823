"""The simulator's unchecked kernels: split, printed, with the checks of their parameters.

One job: turn the fused ``stage_<controller>`` and ``ref_<reference>`` FunctionSpecs into
the ``static inline`` C kernels of the continuous-time loop.  CasADi's
``extract_parametric`` splits each kernel into a part that depends on the parameters only
(evaluated once per run) and the per-stage part, after grouping the parameter-only
factors and terms (:func:`group_parameters`) so that they are hoisted too; a *nominal*
variant of each stage, built with one set of plant symbols, lets CSE merge the terms the
controller's model and the simulated plant share; a reference of one harmonic angle gets
its (sin, cos) advanced by angle addition, a reference polynomial in a clamped function
of t (the Bezier) is printed in Horner form with its values outside the clamp's range
computed once per run.  The parameter validators and the per-run parameter status are printed
here too, from the declared constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..spec.vectors import c_range_helpers
from .c_printer import DOUBLE, Guard, print_guarded_kernel, print_kernel

__all__ = ["HARMONIC_ANCHOR", "group_parameters", "SplitKernel", "split_kernel", "Harmonic",
           "harmonic_form", "Polynomial", "polynomial_form", "finite_expr",
           "finite_by_construction", "Kernels", "render_validators", "param_status",
           "stage_guards", "render_kernels"]

#: a harmonic reference's (sin, cos) is carried from step to step by angle addition and
#: evaluated afresh with sin and cos every this many steps (so the rounding of at most
#: HARMONIC_ANCHOR - 1 rotations accumulates)
HARMONIC_ANCHOR = 32

#: argument kinds that change along a run (the rest are constant parameters); ``umax``
#: stays a kernel argument (its sign is a branch condition of the kernel)
_VARYING = ("x", "ref", "t")
_KEPT = ("umax",)


def _varying(key: str) -> bool:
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
    params = [a for a in spec.args if not _varying(a) and a not in _KEPT]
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
    varying = tuple(a for a in spec.args if _varying(a))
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
    import sympy as sp

    sub = sub or {}
    known = set(params) | set(sub.values())
    groups: dict = {}
    by_def: dict = {}
    memo: dict = {}

    def group(defn):
        if defn.is_Number or defn.is_Symbol:
            return defn
        g = by_def.get(defn)
        if g is None:
            g = by_def[defn] = sp.Dummy(f"g{len(groups)}")
            groups[g] = defn
            known.add(g)
        return g

    def rw(e):
        """(rewritten e, whether it is constant along a run)"""
        hit = memo.get(e)
        if hit is not None:
            return hit
        if not e.args:
            e = sub.get(e, e)
            out = (e, e.is_Number or e in known or not e.free_symbols)
        else:
            parts = [rw(a) for a in e.args]
            if all(c for _, c in parts):
                out = (e.xreplace(sub) if sub else e, True)  # parameter-only: kept whole
            elif isinstance(e, (sp.Mul, sp.Add)):
                par = [a for a, c in parts if c]
                var = [a for a, c in parts if not c]
                single_reciprocal = (len(par) == 1 and isinstance(e, sp.Mul) and
                                     par[0].is_Pow and par[0].exp.is_negative)
                if len(par) >= 2 or single_reciprocal:
                    var = [group(e.func(*par))] + var
                elif par:
                    var = par + var
                out = (e.func(*var, evaluate=False) if len(var) > 1 else var[0], False)
            else:
                args = [a for a, _ in parts]
                out = (e if all(a is b for a, b in zip(args, e.args)) else
                       _rebuild(e, args), False)
        memo[e] = out
        return out

    return [rw(e)[0] for e in exprs], groups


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
    from .sympy_to_casadi import to_casadi

    ins, symbols = {}, {}
    for key, kind in zip(spec.args, spec.arg_kinds()):
        v = ins[key] = ca.SX.sym(kind.name, len(kind.symbols))
        for i, sym in enumerate(kind.symbols):
            symbols[sym] = v[i]
    sub = (dict(zip(spec.kinds["plant_ctrl"].symbols, spec.kinds["plant"].symbols))
           if nominal else None)
    params = {sym for key, kind in zip(spec.args, spec.arg_kinds())
              if not _varying(key) and key not in _KEPT for sym in kind.symbols}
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


@dataclass(frozen=True)
class Harmonic:
    """A reference whose outputs depend on t only through sin(theta) and cos(theta) of one
    angle theta = k t (k free of t): the loop advances (sin, cos) from t to t + dt/2 and
    t + dt by angle addition with sin, cos of k dt/2 and k dt computed once per run.

    ``theta``: split kernel of ``t -> theta``; ``values``: split kernel of
    ``(sin theta, cos theta) -> outputs``; both with the reference's parameters as ``params``.
    """

    theta: SplitKernel
    values: SplitKernel


def harmonic_form(spec) -> Harmonic | None:
    """The :class:`Harmonic` form of a reference FunctionSpec, if it has one.

    Parameters
    ----------
    spec : FunctionSpec
        A reference.

    Returns
    -------
    Harmonic or None
        None unless the outputs depend on t only through sin and cos of one angle k t.
    """
    import sympy as sp

    from .sympy_to_casadi import to_casadi

    kinds = {k.key: k for k in spec.arg_kinds()}
    if "t" not in kinds:
        return None
    (tsym,) = kinds["t"].symbols
    exprs = spec.all_exprs()
    trig = set().union(*(e.atoms(sp.sin, sp.cos) for e in exprs))
    args = {f.args[0] for f in trig}
    if len(args) != 1:
        return None
    (arg,) = args
    if tsym not in arg.free_symbols or sp.simplify(arg.subs(tsym, 0)) != 0 or \
            tsym in sp.diff(arg, tsym).free_symbols:
        return None
    S, C = sp.Symbol("harmonic_sin"), sp.Symbol("harmonic_cos")
    new = [e.xreplace({sp.sin(arg): S, sp.cos(arg): C}) for e in exprs]
    if any(tsym in e.free_symbols for e in new):
        return None
    pkeys = tuple(k for k in spec.args if k != "t")
    pins = [ca.SX.sym(kinds[k].name, len(kinds[k].symbols)) for k in pkeys]
    symbols = {sym: v[i] for k, v in zip(pkeys, pins) for i, sym in enumerate(kinds[k].symbols)}
    t = ca.SX.sym("t")
    sc = ca.SX.sym("sc", 2)
    theta = to_casadi(arg, {**symbols, tsym: t}, {})
    vals = ca.vertcat(*[to_casadi(e, {**symbols, S: sc[0], C: sc[1]}, {}) for e in new])
    return Harmonic(_split(theta, [t], pins, pkeys, ("t",)),
                    _split(vals, [sc], pins, pkeys, ("sc",)))


@dataclass(frozen=True)
class Polynomial:
    """A reference whose outputs are polynomials, with parameter-only coefficients, in
    ``tau = Min(hi, Max(lo, g(t)))`` (the Bezier reference: g is the normalised time).

    ``g``: split kernel of ``t -> g``; ``values``: split kernel of ``tau -> outputs`` in
    Horner form (its ``pre`` part computes the coefficients).  Where g is outside
    [lo, hi) the outputs are those at tau = lo or hi, computed once per run by the same
    kernel (so the same bits as an evaluation there).
    """

    g: SplitKernel
    values: SplitKernel
    lo: float
    hi: float


def _clamp(e, tsym):
    """``(g, lo, hi)`` if ``e`` is ``Min(hi, Max(lo, g))`` or ``Max(lo, Min(hi, g))`` with
    numbers lo < hi and g depending on ``tsym``, else None."""
    import sympy as sp

    for outer, inner in ((sp.Min, sp.Max), (sp.Max, sp.Min)):
        if isinstance(e, outer) and len(e.args) == 2:
            num = [a for a in e.args if a.is_Number]
            sub = [a for a in e.args if isinstance(a, inner) and len(a.args) == 2]
            if len(num) == 1 and len(sub) == 1:
                num2 = [a for a in sub[0].args if a.is_Number]
                g = [a for a in sub[0].args if not a.is_Number]
                if len(num2) == 1 and len(g) == 1 and tsym in g[0].free_symbols:
                    lo, hi = (num2[0], num[0]) if outer is sp.Min else (num[0], num2[0])
                    if lo < hi:
                        return g[0], float(lo), float(hi)
    return None


def polynomial_form(spec) -> Polynomial | None:
    """The :class:`Polynomial` form of a reference FunctionSpec, if it has one.

    Each output is printed as ``c_0 + tau^m (c_m + tau (c_(m+1) + ...))`` (Horner) with
    the coefficients ``c_j`` computed once per run and the powers of tau shared by the
    outputs: the reference's polynomial evaluated in another order (the last bits
    differ).

    Parameters
    ----------
    spec : FunctionSpec
        A reference.

    Returns
    -------
    Polynomial or None
        None unless the outputs are polynomials in one clamped function of t.
    """
    import sympy as sp

    from .sympy_to_casadi import int_power, to_casadi

    kinds = {k.key: k for k in spec.arg_kinds()}
    if "t" not in kinds:
        return None
    (tsym,) = kinds["t"].symbols
    exprs = spec.all_exprs()
    cands = set().union(*(e.atoms(sp.Min, sp.Max) for e in exprs))
    cands = {c for c in cands if tsym in c.free_symbols}
    top = [c for c in cands if not any(c != d and d.has(c) for d in cands)]
    if len(top) != 1 or _clamp(top[0], tsym) is None:
        return None
    (tau,) = top
    g, lo, hi = _clamp(tau, tsym)
    T = sp.Dummy("tau")
    new = [e.xreplace({tau: T}) for e in exprs]
    if any(tsym in e.free_symbols for e in new):
        return None
    try:
        polys = [sp.Poly(e, T) for e in new]
    except sp.PolynomialError:
        return None
    pkeys = tuple(k for k in spec.args if k != "t")
    pins = [ca.SX.sym(kinds[k].name, len(kinds[k].symbols)) for k in pkeys]
    symbols = {sym: v[i] for k, v in zip(pkeys, pins) for i, sym in enumerate(kinds[k].symbols)}
    if any(not (c.free_symbols <= set(symbols)) for p in polys for c in p.all_coeffs()):
        return None
    t, tx = ca.SX.sym("t"), ca.SX.sym("tau")
    memo: dict = {}
    outs = []
    for p in polys:
        cs = [sp.factor(c) for c in reversed(p.all_coeffs())]  # c_0, c_1, ...
        m = next((j for j in range(1, len(cs)) if cs[j] != 0), len(cs))
        acc = ca.SX(0.0)
        if m < len(cs):
            acc = to_casadi(cs[-1], symbols, memo)
            for c in reversed(cs[m:-1]):
                acc = acc * tx + to_casadi(c, symbols, memo) if c != 0 else acc * tx
            acc = acc * int_power(tx, m)
        outs.append(acc + to_casadi(cs[0], symbols, memo) if cs[0] != 0 else acc)
    gx = to_casadi(g, {**symbols, tsym: t}, {})
    return Polynomial(_split(gx, [t], pins, pkeys, ("t",)),
                      _split(ca.vertcat(*outs), [tx], pins, pkeys, ("tau",)), lo, hi)


def _split(out, varying, pins, pkeys, vkeys) -> SplitKernel:
    e, syms, pexprs = ca.extract_parametric(out, ca.vertcat(*pins), {"extract_trivial": True})
    q = ca.SX.sym("q", len(syms))
    e = ca.substitute(e, ca.vertcat(*syms), q)
    pre = ca.Function("pre", pins, [ca.cse(ca.vertcat(*pexprs))])
    run = ca.Function("run", [*varying, q], [ca.cse(e)])
    return SplitKernel(pre, run, tuple(pkeys), tuple(vkeys), (), len(syms))



def finite_expr(v: str, n, always: str = "1") -> str:
    """C condition: ``v[i]`` finite for every index i, as one NaN test.

    v - v is +0 for a finite v, NaN for an infinite or NaN one; a sum of +0 and NaN terms
    cannot overflow.

    Parameters
    ----------
    v : str
        The C array.
    n : int or iterable of int
        The indices (an int: ``range(n)``).
    always : str, optional
        The condition when there is nothing to test.

    Returns
    -------
    str
        The C condition.
    """
    idx = range(n) if isinstance(n, int) else list(n)
    if not idx:
        return always
    terms = " + ".join(f"({v}[{i}] - {v}[{i}])" for i in idx)
    return f"(isnan({terms}) == 0)"


def finite_by_construction(spec) -> set[int]:
    """Indices of the outputs of ``spec`` that are finite whenever its state argument is.

    Parameters
    ----------
    spec : FunctionSpec
        A fused stage (its state argument has key ``x``).

    Returns
    -------
    set of int
        Outputs that are a state component itself, or sin / cos of one (the loop checks
        the state first).
    """
    import sympy as sp

    xs = set(next(k for k in spec.arg_kinds() if k.key == "x" or k.key.startswith("xa_")).symbols)
    out = set()
    for i, e in enumerate(spec.all_exprs()):
        if e in xs or (isinstance(e, (sp.sin, sp.cos)) and e.args[0] in xs):
            out.add(i)
    return out


@dataclass(frozen=True)
class Kernels:
    """The printed kernels of one plant's simulator and what the loops need to know of them.

    ``lines``: the C text; ``harm``: the :class:`Harmonic` form of each harmonic reference
    (by name); ``qoff``: the offset of (sin, cos) of k dt/2 and k dt in such a reference's
    ``qr``; ``nq_ctrl`` / ``nq_ref``: the largest parameter-only vector of a stage / a
    reference (the sizes of ``q`` and ``qr``); ``pre``: C lines a reference needs once per
    run after its ``pre_ref_<name>`` (by name).
    """

    lines: list
    harm: dict
    qoff: dict
    nq_ctrl: int
    nq_ref: int
    pre: dict


def render_validators(specs, h: str) -> list[str]:
    """The C helpers that validate the parameter arguments of ``specs``, once per run.

    Parameters
    ----------
    specs : list of FunctionSpec
        The fused stages, then the references; each declared check is printed once.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines: ``all_finite``, ``all_positive`` and one ``valid_<check>`` per check.
    """
    C = ["/* ---- parameters: validated once per run ---- */",
         *c_range_helpers(DOUBLE, h).strip("\n").split("\n"), ""]
    done = set()
    for s in specs:
        for k in s.arg_kinds():
            if k.check and k.check not in done:
                done.add(k.check)
                C.append(k.vector.c_validator(DOUBLE, h, k.size_macro))
    return C


def param_status(spec, names: dict, h: str, mp: str) -> list[str]:
    """Status the checked wrapper of ``spec`` gives for its parameter arguments.

    Parameters
    ----------
    spec : FunctionSpec
        A fused stage or a reference.
    names : dict
        C expression of each parameter argument, by argument kind key.
    h, mp : str
        Prefixes of the helpers and of the macros.

    Returns
    -------
    list of str
        C lines setting ``s`` to OK, ERR_NONFINITE or ERR_PARAM.
    """
    ks = [k for k in spec.arg_kinds() if not _varying(k.key)]
    # a vector that admits +inf (the voltage limit) is checked for NaN by its validator
    fin = " ||\n      ".join(f"({h}all_finite({names[k.key]}, {k.size_macro}) == 0)"
                             for k in ks if k.vector is None or k.vector.finite_required)
    par = " || ".join(f"({h}valid_{k.check}({names[k.key]}) == 0)" for k in ks if k.check)
    L = [f"if ({fin}) {{", f"  s = {mp}ERR_NONFINITE;"]
    if par:
        L += [f"}} else if ({par}) {{", f"  s = {mp}ERR_PARAM;"]
    return L + ["} else {", f"  s = {mp}OK;", "}"]


def stage_guards(plant, spec) -> list:
    """The checks of a fused stage that its simulator kernel makes before the divisions
    they protect: the gap (``ERR_SINGULAR``), then the input gain p (``ERR_LOW_GAIN``),
    on the kernel's own aux outputs, as the checked API's kernels (``render._guards``).

    Parameters
    ----------
    plant : Plant
        The plant (its thresholds and prefixes).
    spec : FunctionSpec
        A fused ``stage_<controller>``.

    Returns
    -------
    list of Guard
        The guards, in the order the loop reports them.
    """
    tp, mp = plant.prefix.upper(), plant.macro_prefix
    aux = {n: spec.n_out + i for i, (n, _) in enumerate(spec.aux)}
    return [Guard(aux["gap"], f"!(fabs({{w}}) >= {tp}{plant.gap_threshold.name})",
                  f"{mp}ERR_SINGULAR"),
            Guard(aux["p"], f"!(fabs({{w}}) >= {tp}{plant.p_threshold.name})",
                  f"{mp}ERR_LOW_GAIN")]


def render_kernels(plant, ctrls, refs, by_name, h: str) -> Kernels:
    """Print the split kernels of every fused stage (general and nominal) and reference.

    Parameters
    ----------
    plant : Plant
        The plant (its C prefixes).
    ctrls, refs : list
        The registered controllers and references, in registry order.
    by_name : dict
        The plant's FunctionSpecs by name (``stage_<controller>``, ``ref_<reference>``).
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    Kernels
        The C text and the sizes and harmonic forms the loops use.
    """
    p, mp = plant.prefix, plant.macro_prefix
    stage_specs = [by_name[f"stage_{c.name}"] for c in ctrls]
    kinds = stage_specs[0].kinds
    C = ["/* ---- kernels printed from the fused stage and reference FunctionSpecs, split into",
         " * a parameter-only part (once per run) and the per-stage part ---- */"]
    nq = {}
    for c, s in zip(ctrls, stage_specs):
        for nominal in (False, True):
            sk = split_kernel(s, nominal)
            tag = f"{c.name}_nom" if nominal else c.name
            nq[tag] = sk.nq
            C.append(f"/* {s.name}{' (nominal: plant_ctrl = plant)' if nominal else ''} */")
            C.append(print_kernel(sk.pre, f"{h}pre_{tag}", [kinds[a].name for a in sk.params]))
            C.append(print_guarded_kernel(
                sk.run, f"{h}stage_{tag}", [kinds[a].name for a in sk.varying + sk.kept] + ["q"],
                stage_guards(plant, s), f"{mp}OK", storage=f"{mp}SIM_INLINE",
                write_guards=True))
    harm, qoff, pre = {}, {}, {}
    for r in refs:
        s = by_name[f"ref_{r.name}"]
        hf = harmonic_form(s)
        if hf is not None:
            harm[r.name] = hf
            nb, nt = hf.values.nq, hf.theta.nq
            qoff[r.name] = nb + nt  # qr: values' q, theta's q, sin/cos of k dt/2 and k dt
            nq[f"ref_{r.name}"] = nb + nt + 4
            pn = [kinds[a].name for a in hf.values.params]
            C += [f"/* {s.name}: outputs from (sin theta, cos theta), theta = k t */",
                  print_kernel(hf.values.pre, f"{h}pre_ref_{r.name}", pn),
                  print_kernel(hf.theta.pre, f"{h}pre_th_{r.name}", pn),
                  print_kernel(hf.values.run, f"{h}k_sc_{r.name}", ["sc", "q"],
                               storage=f"{mp}SIM_INLINE"),
                  print_kernel(hf.theta.run, f"{h}k_th_{r.name}", ["t", "q"],
                               storage=f"{mp}SIM_INLINE")]
            chk = f"s = ({finite_expr('r', s.n_out)}) ? {mp}OK : {mp}ERR_OVERFLOW;"
            C += [f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
                  " * computed once per run; sc receives sin and cos of theta(t) */",
                  f"static inline int {h}ref_{r.name}_at(double t, int st_p, const double *q,",
                  "                                   double *sc, double *r)", "{", "  int s;",
                  "  double th;", "  if (isfinite(t) == 0) {", f"    s = {mp}ERR_NONFINITE;",
                  f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;", "  } else {",
                  f"    {h}k_th_{r.name}(&t, q + {nb}, &th);", "    sc[0] = sin(th);",
                  "    sc[1] = cos(th);", f"    {h}k_sc_{r.name}(sc, q, r);", f"    {chk}",
                  "  }", "  return s;", "}", "",
                  "/* reference at t = t0 + dt/2 (rot = 0) or t0 + dt (rot = 2): sin and cos of",
                  " * theta(t) from sc0 (at t0) by angle addition, into sc (which may be sc0) */",
                  f"static inline int {h}ref_{r.name}_adv(double t, int st_p, const double *q,",
                  "                                    const double *sc0, int rot, double *sc,",
                  "                                    double *r)",
                  "{", "  int s;", "  double sn;", "  double cn;",
                  f"  const double *cs = q + {nb + nt} + rot;",
                  "  if (isfinite(t) == 0) {", f"    s = {mp}ERR_NONFINITE;",
                  f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;", "  } else {",
                  "    sn = sc0[0] * cs[1] + sc0[1] * cs[0];",
                  "    cn = sc0[1] * cs[1] - sc0[0] * cs[0];", "    sc[0] = sn;", "    sc[1] = cn;",
                  f"    {h}k_sc_{r.name}(sc, q, r);", f"    {chk}", "  }", "  return s;", "}", ""]
            continue
        pf = polynomial_form(s)
        if pf is not None:
            n, nv, ng = s.n_out, pf.values.nq, pf.g.nq
            nq[f"ref_{r.name}"] = nv + ng + 2 * n  # coefficients, g's q, r at lo, r at hi
            pn = [kinds[a].name for a in pf.values.params]
            C += [f"/* {s.name}: polynomials in tau = min({pf.hi:g}, max({pf.lo:g}, g(t))) */",
                  print_kernel(pf.values.pre, f"{h}pre_ref_{r.name}", pn),
                  print_kernel(pf.g.pre, f"{h}pre_g_{r.name}", pn),
                  print_kernel(pf.values.run, f"{h}k_ref_{r.name}", ["tau", "q"],
                               storage=f"{mp}SIM_INLINE"),
                  print_kernel(pf.g.run, f"{h}k_g_{r.name}", ["t", "q"],
                               storage=f"{mp}SIM_INLINE")]
            lo, hi = DOUBLE.lit(pf.lo), DOUBLE.lit(pf.hi)
            C += [f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
                  f" * computed once per run; outside g in [{pf.lo:g}, {pf.hi:g}) the values at the",
                  " * bound, computed once per run */",
                  f"{mp}SIM_INLINE int {h}ref_{r.name}(double t, int st_p, const double *q, double *r)",
                  "{", "  int s;", "  double g;", "  if (isfinite(t) == 0) {",
                  f"    s = {mp}ERR_NONFINITE;", f"  }} else if (st_p != {mp}OK) {{",
                  "    s = st_p;", "  } else {", f"    {h}k_g_{r.name}(&t, q + {nv}, &g);",
                  f"    if (g >= {hi}) {{", *[f"      r[{k}] = q[{nv + ng + n + k}];"
                                             for k in range(n)],
                  f"    }} else if (g < {lo}) {{", *[f"      r[{k}] = q[{nv + ng + k}];"
                                                  for k in range(n)],
                  "    } else {", f"      {h}k_ref_{r.name}(&g, q, r);", "    }",
                  f"    s = ({finite_expr('r', n)}) ? {mp}OK : {mp}ERR_OVERFLOW;", "  }",
                  "  return s;", "}", ""]
            pre[r.name] = [f"{h}pre_g_{r.name}(refp, qr + {nv});", "{",
                           f"  double tau = {lo};", f"  {h}k_ref_{r.name}(&tau, qr, qr + {nv + ng});",
                           f"  tau = {hi};", f"  {h}k_ref_{r.name}(&tau, qr, qr + {nv + ng + n});",
                           "}"]
            continue
        sk = split_kernel(s)
        nq[f"ref_{r.name}"] = sk.nq
        C.append(f"/* {s.name} */")
        C.append(print_kernel(sk.pre, f"{h}pre_ref_{r.name}", [kinds[a].name for a in sk.params]))
        C.append(print_kernel(sk.run, f"{h}k_ref_{r.name}", ["t", "q"],
                              storage=f"{mp}SIM_INLINE"))
        C += [f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
              " * computed once per run */",
              f"{mp}SIM_INLINE int {h}ref_{r.name}(double t, int st_p, const double *q, double *r)",
              "{", "  int s;", "  if (isfinite(t) == 0) {", f"    s = {mp}ERR_NONFINITE;",
              f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;", "  } else {",
              f"    {h}k_ref_{r.name}(&t, q, r);",
              f"    s = ({finite_expr('r', s.n_out)}) ? {mp}OK : {mp}ERR_OVERFLOW;", "  }",
              "  return s;", "}", ""]
    nq_ctrl = max(nq[f"{c.name}{v}"] for c in ctrls for v in ("", "_nom"))
    nq_ref = max(nq[f"ref_{r.name}"] for r in refs)
    return Kernels(C, harm, qoff, nq_ctrl, nq_ref, pre)
