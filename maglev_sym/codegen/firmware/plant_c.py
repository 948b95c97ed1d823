"""The plant's RK4 advance, printed from its vector field: the simulated rig of the
firmware simulation and of the closed-loop PIL (double precision; not a firmware part).

``<prefix>fw_plant_advance(x, u, plant, dt, n_sub, x_next)`` integrates x' = f(x, u)
with u held over ``n_sub`` RK4 steps of ``dt`` (one sample period of the controller),
checking the gap before every stage (no division by a zero gap) and the result.
"""

from __future__ import annotations

import casadi as ca

from ..c_printer import Guard, print_guarded_kernel
from ..sympy_to_casadi import to_casadi
from .names import FwNames

__all__ = ["plant_prototype", "plant_lines"]


def plant_prototype(n: FwNames) -> list[str]:
    T = n.T
    return [f"int {n.p}fw_plant_advance(const {T} *x, {T} u, const {n.t('plant')} *plant,",
            f"    {T} dt, long n_sub, {T} *x_next);", ""]


def _rhs(n: FwNames) -> ca.Function:
    pl = n.plant
    x = ca.SX.sym("x", pl.n)
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("plant", len(pl.params.symbols))
    m = dict(zip(pl.state_symbols, [x[i] for i in range(pl.n)]))
    m[pl.u] = u[0]
    m.update(zip(pl.params.symbols, [p[i] for i in range(len(pl.params.symbols))]))
    memo: dict = {}
    f = pl.vector_field()
    out = [to_casadi(pl.gap, m, memo)] + [to_casadi(f[i], m, memo) for i in range(pl.n)]
    return ca.Function("rhs", [x, u, p], [ca.vertcat(*out)])


def _rk4_lines(n: FwNames) -> list[str]:
    """``<h>rk4``: one classical RK4 step of ``dt`` with u held, in place."""
    T, h, mp, nx = n.T, n.h, n.mp, n.plant.n
    return ["/* one RK4 step of dt with u held: xcur advanced in place on success (the status",
            " * of the first failing stage otherwise, xcur then unchanged) */",
            f"static int {h}rk4({T} *xcur, {T} u, const {T} *pvec, {T} dt)", "{",
            "  static const double c_stage[4] = {0.0, 0.5, 0.5, 1.0};",
            f"  {T} xstage[{mp}NX];", f"  {T} slope[4][{nx + 1}];", f"  int status = {mp}OK;",
            "  int i;", "  int j;",
            f"  for (j = 0; (j < 4) && (status == {mp}OK); ++j) {{",
            f"    for (i = 0; i < {mp}NX; ++i) {{",
            "      xstage[i] = (j == 0) ? xcur[i] : (xcur[i] + (c_stage[j] * dt * slope[j - 1][i + 1]));",
            "    }",
            f"    if ({h}all_finite(xstage, {mp}NX) == 0) {{", f"      status = {mp}ERR_OVERFLOW;",
            "    } else {", f"      status = {h}rhs(xstage, &u, pvec, slope[j]);", "    }", "  }",
            f"  if (status == {mp}OK) {{", f"    for (i = 0; i < {mp}NX; ++i) {{",
            "      xcur[i] = xcur[i] + ((dt / 6.0) * (slope[0][i + 1] + (2.0 * slope[1][i + 1]) +",
            "                                          (2.0 * slope[2][i + 1]) + slope[3][i + 1]));",
            "    }", "  }", "  return status;", "}", ""]


def plant_lines(n: FwNames, gap_min: str) -> list[str]:
    """The C of the plant's right-hand side, ``<h>rk4`` and ``<prefix>fw_plant_advance``."""
    T, p, h, mp = n.T, n.p, n.h, n.mp
    fabs = n.prec.fn("fabs")
    guard = Guard(0, f"!({fabs}({{w}}) >= {gap_min})", f"{mp}ERR_SINGULAR")
    L = ["/* (gap, f(x, u)): the gap first, tested before f is evaluated */",
         print_guarded_kernel(_rhs(n), f"{h}rhs", ["x", "u", "plant"], [guard], f"{mp}OK",
                              n.prec), *_rk4_lines(n),
         f"int {p}fw_plant_advance(const {T} *x, {T} u, const {n.t('plant')} *plant,",
         f"    {T} dt, long n_sub, {T} *x_next)", "{", "  int status;",
         "  if ((x == NULL) || (plant == NULL) || (x_next == NULL)) {",
         f"    status = {mp}ERR_NULL;", "  } else {", f"    {T} pvec[{mp}NPLANT];",
         f"    {h}plant_vector(plant, pvec);",
         f"    if (({h}all_finite(x, {mp}NX) == 0) || ({h}all_finite(pvec, {mp}NPLANT) == 0) ||",
         f"        ({h}all_finite(&u, 1) == 0) || ({h}all_finite(&dt, 1) == 0)) {{",
         f"      status = {mp}ERR_NONFINITE;",
         f"    }} else if (({h}valid_plant(pvec) == 0) || !(dt > 0.0) || (n_sub < 1L)) {{",
         f"      status = {mp}ERR_PARAM;", "    } else {", f"      {T} xcur[{mp}NX];",
         "      long step;", f"      {h}copy(xcur, x, {mp}NX);", f"      status = {mp}OK;",
         f"      for (step = 0L; (step < n_sub) && (status == {mp}OK); ++step) {{",
         f"        status = {h}rk4(xcur, u, pvec, dt);", "      }",
         f"      if ((status == {mp}OK) && ({h}all_finite(xcur, {mp}NX) == 0)) {{",
         f"        status = {mp}ERR_OVERFLOW;", "      }", f"      if (status == {mp}OK) {{",
         f"        {h}copy(x_next, xcur, {mp}NX);", "      }", "    }", "  }", "  return status;",
         "}", ""]
    return L
