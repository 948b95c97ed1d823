"""The simulator's kernels: the fused stages printed, with the checks of their parameters.

One job: turn the fused ``stage_<controller>`` FunctionSpecs into the ``static inline``
C kernels of the continuous-time loop in the regular form (:mod:`.stages`), split into
a parameter-only part (once per run) and the per-stage part (:mod:`.split`), each
stage writing its gap first and testing its regularised input gain before the divisions
by k (:func:`regular_guards`); collect the reference kernels (:mod:`.refs`); print the
parameter validators and the per-run parameter status from the declared constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ...spec.vectors import c_range_helpers
from ..c_printer import DOUBLE, Guard, print_guarded_kernel, print_kernel
from ..sympy_to_casadi import to_casadi
from .refs import render_reference
from .split import is_varying, split_kernel
from .stages import exact_l_pairs, regular_stage

__all__ = ["finite_by_construction", "Kernels", "render_validators", "param_status",
           "gap_kernel", "regular_guards", "render_kernels", "MODEL_TAG", "stage_models"]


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
    ks = [k for k in spec.arg_kinds() if not is_varying(k.key)]
    # a vector that admits +inf (the voltage limit) is checked for NaN by its validator
    fin = " ||\n      ".join(f"({h}all_finite({names[k.key]}, {k.size_macro}) == 0)"
                             for k in ks if k.vector is None or k.vector.finite_required)
    par = " || ".join(f"({h}valid_{k.check}({names[k.key]}) == 0)" for k in ks if k.check)
    L = [f"if ({fin}) {{", f"  s = {mp}ERR_NONFINITE;"]
    if par:
        L += [f"}} else if ({par}) {{", f"  s = {mp}ERR_PARAM;"]
    return L + ["} else {", f"  s = {mp}OK;", "}"]


def gap_kernel(plant, xname: str, h: str) -> list[str]:
    """C of ``<h>gap(x, &g)``: the plant's gap function G(x), with which the loop forms
    k = x_n / G from the initial state (the stage kernels read the current as k)."""
    x = ca.SX.sym(xname, plant.n)
    g = to_casadi(plant.gap, dict(zip(plant.state_symbols, [x[i] for i in range(plant.n)])), {})
    return ["/* the gap function G(x) (k = x_n / G at the start of a run) */",
            print_kernel(ca.Function("gap", [x], [g]), f"{h}gap", [xname])]


def regular_guards(plant, spec) -> list:
    """The guards of a regular-form stage (:mod:`.stages`), in the order it makes them:
    the gap G and the flag ``gap_l`` (1: the crossing is singular, a mismatched
    inductance or a law that is not linearizing) are not checked, only written first (the
    loop reads them whatever the kernel's status: it logs the current k G and stops on
    the gap, :func:`.checks.render_checks`); then the regularised gain p (|p| >=
    P_MIN) before the divisions by k.  ``excess`` (clip(u) - u) is tested by the loop.

    Parameters
    ----------
    plant : Plant
        The plant (its thresholds and prefixes).
    spec : FunctionSpec
        A regular ``stage_<controller>``.

    Returns
    -------
    list of Guard
        The guards.
    """
    tp, mp = plant.prefix.upper(), plant.macro_prefix
    kinds = {"gap": (None, f"{mp}ERR_NONFINITE"),
             "gap_l": (None, f"{mp}ERR_SINGULAR"),
             "p": (f"!(fabs({{w}}) >= {tp}{plant.p_threshold.name})", f"{mp}ERR_LOW_GAIN"),
             }
    order = {"gap": 0, "gap_l": 1, "p": 2}
    return sorted([Guard(spec.n_out + i, *kinds[n]) for i, (n, e) in enumerate(spec.aux)
                   if n in order and not (n == "gap_l" and e.is_Number and e == 0)],
                  key=lambda gd: order[[n for n, _ in spec.aux][gd.index - spec.n_out]])


#: the C name suffix of each stage variant (:data:`.stages.MODELS`) and its comment
MODEL_TAG = {"general": "", "nominal": "_nom", "exact_l": "_exl"}
MODEL_NOTE = {"general": "", "nominal": " (nominal: plant_ctrl = plant)",
              "exact_l": " (exact_l: plant_ctrl's inductance = plant's)"}


def stage_models(plant, controller_name: str) -> tuple:
    """The stage variants a controller's loops exist for: general and nominal, and
    exact_l where :func:`.stages.exact_l_pairs` gives one."""
    extra = ("exact_l",) if exact_l_pairs(plant, controller_name) else ()
    return ("general", "nominal") + extra


def render_kernels(plant, ctrls, refs, by_name, h: str) -> Kernels:
    """Print the split kernels of every fused stage (general, nominal, exact_l) and reference.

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
    mp = plant.macro_prefix
    kinds = by_name[f"stage_{ctrls[0].name}"].kinds
    C = ["/* ---- kernels printed from the fused stage and reference FunctionSpecs, split into",
         " * a parameter-only part (once per run) and the per-stage part ---- */"]
    C += gap_kernel(plant, kinds["x"].name, h)
    nq = {}
    for c in ctrls:
        for model in stage_models(plant, c.name):
            s = regular_stage(plant, c.name, model)
            sk = split_kernel(s, model == "nominal")
            tag = c.name + MODEL_TAG[model]
            nq[tag] = sk.nq
            C.append(f"/* {s.name}{MODEL_NOTE[model]} */")
            C.append(print_kernel(sk.pre, f"{h}pre_{tag}", [kinds[a].name for a in sk.params]))
            C.append(print_guarded_kernel(
                sk.run, f"{h}stage_{tag}", [kinds[a].name for a in sk.varying + sk.kept] + ["q"],
                regular_guards(plant, s), f"{mp}OK", storage=f"{mp}SIM_INLINE",
                write_guards=True))
    harm, qoff, pre = {}, {}, {}
    for r in refs:
        rk = render_reference(plant, r, by_name[f"ref_{r.name}"], kinds, h)
        C += rk.lines
        nq[f"ref_{r.name}"] = rk.nq
        if rk.harm is not None:
            harm[r.name], qoff[r.name] = rk.harm, rk.qoff
        if rk.pre is not None:
            pre[r.name] = rk.pre
    nq_ctrl = max(nq[c.name + MODEL_TAG[m]] for c in ctrls for m in stage_models(plant, c.name))
    nq_ref = max(nq[f"ref_{r.name}"] for r in refs)
    return Kernels(C, harm, qoff, nq_ctrl, nq_ref, pre)
