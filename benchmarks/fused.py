"""Prototype of a generated fused closed-loop stage kernel (what-if E of the benchmarks).

Uses the project's own pipeline unchanged -- the SymPy derivation, ``to_casadi``,
``ca.cse`` and ``c_printer.print_kernel`` -- to print, for each controller, *one*
kernel that evaluates the sine reference, the controller and the plant at a stage::

    static void wi_k_stage_<controller>(const double *x, const double *t,
        const double *refp, const double *plant_ctrl, const double *plant_sim,
        const double *gains, double *out)
    out = (u, p, x1*, sin x1, xdot1, xdot2, R x3 / L, L)

Because the three parts are one CasADi function, ``ca.cse`` computes sin/cos x1 and
sin/cos(w t) once.  The plant is control affine, xdot3 = u/L - R x3/L, so the simulator
adds the input term after clipping u (as the generated plant_rhs computes it).

With ``prepare=True`` (what-if F) ``ca.extract_parametric`` also moves the operations
that depend only on the parameter vectors into a kernel
``wi_k_prepare_<controller>(refp, plant_ctrl, plant_sim, gains, pre)`` run once per
run; the stage kernel then takes ``pre`` as a seventh argument.

Nothing here is written into the package or generated/.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

from maglev_sym import controllers, references
from maglev_sym.codegen.c_printer import print_kernel
from maglev_sym.codegen.sympy_to_casadi import to_casadi
from maglev_sym.model import PLANT_SYMBOLS, STATE, L, R, t, vector_field, x3

__all__ = ["OUTPUTS", "stage_function", "prepared_functions", "write_header"]

OUTPUTS = ("u", "p", "x1_ref", "sin_x1", "xdot1", "xdot2", "R_x3_over_L", "L")
ARGS = ["x", "t", "refp", "plant_ctrl", "plant_sim", "gains"]


def stage_function(controller: str) -> ca.Function:
    """The fused CasADi SX function of one RK4 stage (sine reference)."""
    gain_syms = (controllers.NESTED_GAIN_SYMBOLS if controller == "nested"
                 else controllers.SLIDING_GAIN_SYMBOLS)
    x = ca.SX.sym("x", 3)
    ts = ca.SX.sym("t", 1)
    refp = ca.SX.sym("refp", 3)
    pc = ca.SX.sym("plant_ctrl", 8)
    ps = ca.SX.sym("plant_sim", 8)
    g = ca.SX.sym("gains", len(gain_syms))
    sym_ref = {t: ts[0], **{s: refp[i] for i, s in enumerate(references.SINE_SYMBOLS)}}
    memo: dict = {}
    ref = [to_casadi(e, sym_ref, memo) for e in references.sine()]
    sym_c = {**{s: x[i] for i, s in enumerate(STATE)},
             **{s: pc[i] for i, s in enumerate(PLANT_SYMBOLS)},
             **{s: g[i] for i, s in enumerate(gain_syms)},
             **{s: ref[k] for k, s in enumerate(controllers.REF)}}
    ctrl = (controllers.nested_saturation() if controller == "nested"
            else controllers.sliding_mode())
    memo_c: dict = {}
    u_sx, p_sx = to_casadi(ctrl["u"], sym_c, memo_c), to_casadi(ctrl["p"], sym_c, memo_c)
    sym_p = {**{s: x[i] for i, s in enumerate(STATE)},
             **{s: ps[i] for i, s in enumerate(PLANT_SYMBOLS)}}
    memo_p: dict = {}
    f = vector_field()
    xdot2 = to_casadi(f[1], sym_p, memo_p)
    drift3 = to_casadi(R * x3 / L, sym_p, memo_p)
    out = ca.cse(ca.vertcat(u_sx, p_sx, ref[0], ca.sin(x[0]), x[1], xdot2, drift3,
                            ps[PLANT_SYMBOLS.index(L)]))
    return ca.Function(f"wi_k_stage_{controller}", [x, ts, refp, pc, ps, g], [out], ARGS,
                       ["out"])


def prepared_functions(controller: str) -> tuple[ca.Function, ca.Function]:
    """(prepare, stage): the stage kernel with its parameter-only operations hoisted."""
    f = stage_function(controller)
    ins = [f.sx_in(i) for i in range(f.n_in())]
    out = f.call(ins)[0]
    expr, syms, pars = ca.extract_parametric(out, ca.vertcat(*ins[2:]))
    pre = ca.vertcat(*syms)
    prep = ca.Function(f"wi_k_prepare_{controller}", ins[2:], [ca.cse(ca.vertcat(*pars))],
                       ARGS[2:], ["pre"])
    stage = ca.Function(f"wi_k_stage_{controller}", ins + [pre], [ca.cse(expr)], ARGS + ["pre"],
                        ["out"])
    return prep, stage


def write_header(path: Path, prepare: bool = False) -> Path:
    """Print both fused kernels into ``path`` (a header included by whatif.c)."""
    parts = ["/* Printed by benchmarks/fused.py with maglev_sym.codegen.c_printer: a prototype "
             "of a\n * fused stage kernel, out = (" + ", ".join(OUTPUTS) + "). */\n"]
    for c in ("nested", "sliding"):
        if prepare:
            prep, stage = prepared_functions(c)
            parts.append(f"#define WI_NPRE_{c.upper()} {prep.nnz_out(0)}\n")
            parts.append(print_kernel(prep, f"wi_k_prepare_{c}", ARGS[2:]))
            parts.append(print_kernel(stage, f"wi_k_stage_{c}", ARGS + ["pre"]))
        else:
            parts.append(print_kernel(stage_function(c), f"wi_k_stage_{c}", ARGS))
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
