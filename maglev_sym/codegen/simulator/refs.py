"""The simulator's reference kernels: their special forms, printed.

One job: turn each ``ref_<reference>`` FunctionSpec into the C the continuous-time loop
calls.  A reference of one harmonic angle gets its (sin, cos) advanced by angle addition
(:func:`harmonic_form`); a reference polynomial in a clamped function of t (the Bezier)
is printed in Horner form with its values outside the clamp's range computed once per
run (:func:`polynomial_form`); any other reference is split into its parameter-only and
per-call parts.  Each is wrapped into ``<h>ref_<name>`` with the checks of the checked
API's ``ref_<name>`` (:func:`render_reference`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..c_printer import DOUBLE, finite_expr, print_kernel
from ..sympy_to_casadi import int_power, to_casadi
from .split import SplitKernel, split_function, split_kernel

__all__ = ["HARMONIC_ANCHOR", "Harmonic", "harmonic_form", "Polynomial", "polynomial_form",
           "RefKernel", "render_reference"]


#: a harmonic reference's (sin, cos) is carried from step to step by angle addition and
#: evaluated afresh with sin and cos every this many steps (so the rounding of at most
#: HARMONIC_ANCHOR - 1 rotations accumulates)
HARMONIC_ANCHOR = 32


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
    return Harmonic(split_function(theta, [t], pins, pkeys, ("t",)),
                    split_function(vals, [sc], pins, pkeys, ("sc",)))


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
    return Polynomial(split_function(gx, [t], pins, pkeys, ("t",)),
                      split_function(ca.vertcat(*outs), [tx], pins, pkeys, ("tau",)), lo, hi)


@dataclass(frozen=True)
class RefKernel:
    """The printed kernels of one reference: ``lines`` (C), ``nq`` (the size of its part
    of ``qr``), ``harm`` (its :class:`Harmonic` form or None), ``qoff`` (offset of sin, cos
    of k dt/2 and k dt in ``qr``, harmonic only), ``pre`` (C lines the run needs after its
    ``pre_ref_<name>``, polynomial only)."""

    lines: list
    nq: int
    harm: Harmonic | None = None
    qoff: int | None = None
    pre: list | None = None


def _parts(values: SplitKernel, time: SplitKernel, name: str, vk: str, tk: str, vin: str,
           pn: list, h: str, mp: str) -> list[str]:
    """The four kernels of a reference in a special form: the values' and the time map's
    parameter-only parts (``pre_ref_<name>``, ``pre_<tk>_<name>``) and per-call parts
    (``k_<vk>_<name>(vin, q)``, ``k_<tk>_<name>(t, q)``)."""
    return [print_kernel(values.pre, f"{h}pre_ref_{name}", pn),
            print_kernel(time.pre, f"{h}pre_{tk}_{name}", pn),
            print_kernel(values.run, f"{h}k_{vk}_{name}", [vin, "q"], storage=f"{mp}SIM_INLINE"),
            print_kernel(time.run, f"{h}k_{tk}_{name}", ["t", "q"], storage=f"{mp}SIM_INLINE")]


def _wrapper(head: list[str], decls: list[str], body: list[str], mp: str) -> list[str]:
    """A reference-at-t function: ``head`` (comment and prototype), its locals, then the
    checks of the checked API (t finite, the parameters' status st_p) around ``body``."""
    return [*head, "{", "  int s;", *decls, "  if (isfinite(t) == 0) {",
            f"    s = {mp}ERR_NONFINITE;", f"  }} else if (st_p != {mp}OK) {{", "    s = st_p;",
            "  } else {", *body, "  }", "  return s;", "}", ""]


def render_reference(plant, r, s, kinds: dict, h: str) -> RefKernel:
    """Print the kernels of reference ``r`` (its FunctionSpec ``s``) and its wrappers.

    Parameters
    ----------
    plant : Plant
        The plant (its C prefixes).
    r : Reference
        The registered reference.
    s : FunctionSpec
        Its ``ref_<name>`` spec.
    kinds : dict
        The argument kinds by key (their C names).
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    RefKernel
        The C text and what the loops and the entry point need of it.
    """
    p, mp = plant.prefix, plant.macro_prefix
    ok = f"{mp}OK : {mp}ERR_OVERFLOW;"
    hf = harmonic_form(s)
    if hf is not None:
        nb, nt = hf.values.nq, hf.theta.nq
        pn = [kinds[a].name for a in hf.values.params]
        chk = f"    s = ({finite_expr('r', s.n_out)}) ? {ok}"
        C = [f"/* {s.name}: outputs from (sin theta, cos theta), theta = k t */",
             *_parts(hf.values, hf.theta, r.name, "sc", "th", "sc", pn, h, mp)]
        C += _wrapper([f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
                       " * computed once per run; sc receives sin and cos of theta(t) */",
                       f"static inline int {h}ref_{r.name}_at(double t, int st_p, const double *q,",
                       "                                   double *sc, double *r)"],
                      ["  double th;"],
                      [f"    {h}k_th_{r.name}(&t, q + {nb}, &th);", "    sc[0] = sin(th);",
                       "    sc[1] = cos(th);", f"    {h}k_sc_{r.name}(sc, q, r);", chk], mp)
        C += _wrapper(["/* reference at t = t0 + dt/2 (rot = 0) or t0 + dt (rot = 2): sin and cos of",
                       " * theta(t) from sc0 (at t0) by angle addition, into sc (which may be sc0) */",
                       f"static inline int {h}ref_{r.name}_adv(double t, int st_p, const double *q,",
                       "                                    const double *sc0, int rot, double *sc,",
                       "                                    double *r)"],
                      ["  double sn;", "  double cn;", f"  const double *cs = q + {nb + nt} + rot;"],
                      ["    sn = sc0[0] * cs[1] + sc0[1] * cs[0];",
                       "    cn = sc0[1] * cs[1] - sc0[0] * cs[0];", "    sc[0] = sn;",
                       "    sc[1] = cn;", f"    {h}k_sc_{r.name}(sc, q, r);", chk], mp)
        # qr: values' q, theta's q, sin/cos of k dt/2 and k dt
        return RefKernel(C, nb + nt + 4, harm=hf, qoff=nb + nt)
    proto = [f"/* reference at t: the checks of {p}ref_{r.name}, its parameters' status st_p",
             " * computed once per run */",
             f"{mp}SIM_INLINE int {h}ref_{r.name}(double t, int st_p, const double *q, double *r)"]
    pf = polynomial_form(s)
    if pf is not None:
        n, nv, ng = s.n_out, pf.values.nq, pf.g.nq
        pn = [kinds[a].name for a in pf.values.params]
        lo, hi = DOUBLE.lit(pf.lo), DOUBLE.lit(pf.hi)
        C = [f"/* {s.name}: polynomials in tau = min({pf.hi:g}, max({pf.lo:g}, g(t))) */",
             *_parts(pf.values, pf.g, r.name, "ref", "g", "tau", pn, h, mp)]
        proto[1] = (f" * computed once per run; outside g in [{pf.lo:g}, {pf.hi:g}) the values at the\n"
                    " * bound, computed once per run */")
        C += _wrapper(proto, ["  double g;"],
                      [f"    {h}k_g_{r.name}(&t, q + {nv}, &g);", f"    if (g >= {hi}) {{",
                       *[f"      r[{k}] = q[{nv + ng + n + k}];" for k in range(n)],
                       f"    }} else if (g < {lo}) {{",
                       *[f"      r[{k}] = q[{nv + ng + k}];" for k in range(n)],
                       "    } else {", f"      {h}k_ref_{r.name}(&g, q, r);", "    }",
                       f"    s = ({finite_expr('r', n)}) ? {ok}"], mp)
        pre = [f"{h}pre_g_{r.name}(refp, qr + {nv});", "{", f"  double tau = {lo};",
               f"  {h}k_ref_{r.name}(&tau, qr, qr + {nv + ng});", f"  tau = {hi};",
               f"  {h}k_ref_{r.name}(&tau, qr, qr + {nv + ng + n});", "}"]
        return RefKernel(C, nv + ng + 2 * n, pre=pre)  # coefficients, g's q, r at lo, at hi
    sk = split_kernel(s)
    C = [f"/* {s.name} */",
         print_kernel(sk.pre, f"{h}pre_ref_{r.name}", [kinds[a].name for a in sk.params]),
         print_kernel(sk.run, f"{h}k_ref_{r.name}", ["t", "q"], storage=f"{mp}SIM_INLINE")]
    C += _wrapper(proto, [], [f"    {h}k_ref_{r.name}(&t, q, r);",
                              f"    s = ({finite_expr('r', s.n_out)}) ? {ok}"], mp)
    return RefKernel(C, sk.nq)
