"""The simulator's unchecked kernels: split, printed, with the checks of their parameters.

One job: turn the fused ``stage_<controller>`` and ``ref_<reference>`` FunctionSpecs into
the ``static inline`` C kernels of the continuous-time loop.  CasADi's
``extract_parametric`` splits each kernel into a part that depends on the parameters only
(evaluated once per run) and the per-stage part; a *nominal* variant of each stage, built
with one set of plant symbols, lets CSE merge the terms the controller's model and the
simulated plant share; a reference of one harmonic angle gets its (sin, cos) advanced by
angle addition.  The parameter validators and the per-run parameter status are printed
here too, from the declared constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..spec.vectors import c_range_helpers
from .c_printer import DOUBLE, print_kernel

__all__ = ["SplitKernel", "split_kernel", "Harmonic", "harmonic_form", "finite_expr",
           "finite_by_construction", "Kernels", "render_validators", "param_status",
           "render_kernels"]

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
    from .render import build_casadi_function

    f = build_casadi_function(spec)
    ins = dict(zip(spec.args, f.sx_in()))
    (out,) = f.call([ins[a] for a in spec.args])
    params = [a for a in spec.args if not _varying(a) and a not in _KEPT]
    if nominal:
        out = ca.substitute(out, ins["plant_ctrl"], ins["plant"])
        params.remove("plant_ctrl")
    e, syms, pexprs = ca.extract_parametric(out, ca.vertcat(*[ins[a] for a in params]),
                                            {"extract_trivial": True})
    q = ca.SX.sym("q", len(syms))
    e = ca.substitute(e, ca.vertcat(*syms), q)
    varying = tuple(a for a in spec.args if _varying(a))
    kept = tuple(a for a in spec.args if a in _KEPT)
    pre = ca.Function("pre", [ins[a] for a in params], [ca.cse(ca.vertcat(*pexprs))])
    run = ca.Function("run", [ins[a] for a in varying + kept] + [q], [ca.cse(e)])
    return SplitKernel(pre, run, tuple(params), varying, kept, len(syms))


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
    reference (the sizes of ``q`` and ``qr``).
    """

    lines: list
    harm: dict
    qoff: dict
    nq_ctrl: int
    nq_ref: int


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
            C.append(print_kernel(sk.run, f"{h}stage_{tag}",
                                  [kinds[a].name for a in sk.varying + sk.kept] + ["q"],
                                  storage=f"{mp}SIM_INLINE"))
    harm, qoff = {}, {}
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
                  " * theta(t) from sc0 (at t0) by angle addition */",
                  f"static inline int {h}ref_{r.name}_adv(double t, int st_p, const double *q,",
                  "                                    const double *sc0, int rot, double *r)",
                  "{", "  int s;", "  double sc[2];", f"  const double *cs = q + {nb + nt} + rot;",
                  "  if (isfinite(t) == 0) {", f"    s = {mp}ERR_NONFINITE;",
                  f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;", "  } else {",
                  "    sc[0] = sc0[0] * cs[1] + sc0[1] * cs[0];",
                  "    sc[1] = sc0[1] * cs[1] - sc0[0] * cs[0];",
                  f"    {h}k_sc_{r.name}(sc, q, r);", f"    {chk}", "  }", "  return s;", "}", ""]
            continue
        sk = split_kernel(s)
        nq[f"ref_{r.name}"] = sk.nq
        C.append(f"/* {s.name} */")
        C.append(print_kernel(sk.pre, f"{h}pre_ref_{r.name}", [kinds[a].name for a in sk.params]))
        C.append(print_kernel(sk.run, f"{h}k_ref_{r.name}", ["t", "q"],
                              storage=f"{mp}SIM_INLINE"))
        C += [f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
              " * computed once per run */",
              f"static inline int {h}ref_{r.name}(double t, int st_p, const double *q, double *r)",
              "{", "  int s;", "  if (isfinite(t) == 0) {", f"    s = {mp}ERR_NONFINITE;",
              f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;", "  } else {",
              f"    {h}k_ref_{r.name}(&t, q, r);",
              f"    s = ({finite_expr('r', s.n_out)}) ? {mp}OK : {mp}ERR_OVERFLOW;", "  }",
              "  return s;", "}", ""]
    nq_ctrl = max(nq[f"{c.name}{v}"] for c in ctrls for v in ("", "_nom"))
    nq_ref = max(nq[f"ref_{r.name}"] for r in refs)
    return Kernels(C, harm, qoff, nq_ctrl, nq_ref)
