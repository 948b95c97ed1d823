"""The derived observer (:mod:`maglev_sym.symbolic.observer`), printed as C.

Three pieces: ``<h>obs_pre`` (Ad, B0, B1 and L from the plant, Ts and the bandwidth: once,
in init), ``<h>phi`` (the known input phi of the measurements: once per sample) and
``<h>obs_update`` (the first-order-hold prediction and the correction by the measured
chain state, written to a new estimate: the context changes only when the whole step
succeeds).
"""

from __future__ import annotations

import casadi as ca

from ...symbolic.observer import LAMBDA, TS, derive_observer
from ..c_printer import print_kernel
from ..sympy_to_casadi import to_casadi
from .names import FwNames

__all__ = ["observer_struct", "observer_functions", "n_chain"]


def n_chain(n: FwNames) -> int:
    """The size of the observed chain."""
    return derive_observer(n.plant).n


def observer_struct(n: FwNames) -> list[str]:
    """The typedef of the observer's part of a context."""
    T, no = n.T, n_chain(n)
    return ["/* the observer of the unmeasured states (docs/FIRMWARE_STEP.md): the discrete",
            " * matrices, set by init, and the estimate of the observed chain */",
            "typedef struct {",
            f"  {T} ad[{no * no}]; /* exp(A Ts), row-major */",
            f"  {T} b0[{no * no}]; /* first-order hold: weight of phi at the previous sample */",
            f"  {T} b1[{no * no}]; /* ... and at this sample */",
            f"  {T} l[{no}]; /* the current estimator's gain */",
            f"  {T} xhat[{no}]; /* the estimate of the chain (" + ", ".join(
                n.plant.state[i].name for i in derive_observer(n.plant).chain) + ") */",
            f"  {T} phi_prev[{no}]; /* phi at the previous sample */",
            "  int started; /* 0 until the first sample has set the estimate */",
            f"}} {n.t('observer')};", ""]


def _pre_function(n: FwNames) -> ca.Function:
    obs = derive_observer(n.plant)
    syms = n.plant.params.symbols
    p = ca.SX.sym("plant", len(syms))
    tw = ca.SX.sym("tw", 2)
    m = dict(zip(syms, [p[i] for i in range(len(syms))]))
    m[TS], m[LAMBDA] = tw[0], tw[1]
    memo: dict = {}
    out = [to_casadi(e, m, memo) for M in (obs.Ad, obs.B0, obs.B1) for e in M] + \
          [to_casadi(e, m, memo) for e in obs.L]
    return ca.Function("obs_pre", [p, tw], [ca.vertcat(*out)])


def _phi_function(n: FwNames) -> ca.Function:
    obs = derive_observer(n.plant)
    xs = n.plant.state_symbols
    syms = n.plant.params.symbols
    y = ca.SX.sym("y", len(obs.measured))
    p = ca.SX.sym("plant", len(syms))
    m = dict(zip(syms, [p[i] for i in range(len(syms))]))
    m.update({xs[i]: y[k] for k, i in enumerate(obs.measured)})
    memo: dict = {}
    return ca.Function("phi", [y, p], [ca.vertcat(*[to_casadi(e, m, memo) for e in obs.phi])])


def observer_functions(n: FwNames) -> list[str]:
    """The C of ``<h>obs_pre``, ``<h>phi`` and ``<h>obs_update``."""
    T, h, no = n.T, n.h, n_chain(n)
    obs = derive_observer(n.plant)
    c = obs.measured_chain
    L = ["/* Ad, B0, B1 (row-major) and L of the observer: tw = (Ts, lambda = exp(-bandwidth Ts)) */",
         print_kernel(_pre_function(n), f"{h}obs_pre", ["plant", "tw"], n.prec),
         "/* phi(y): the known input of the observed chain, from the measurements */",
         print_kernel(_phi_function(n), f"{h}phi", ["y", "plant"], n.prec)]
    L += ["/* the new estimate from the measured chain state yc and phi at this sample: the",
          " * first-order-hold prediction, then the correction (the first sample sets the",
          " * measured state and zero for the others) */",
          f"static void {h}obs_update(const {n.t('observer')} *o, const {T} *phi, {T} yc, "
          f"{T} *xhat)", "{",
          f"  {T} xm[{no}];", f"  {T} innovation;", "  int i;", "  int j;",
          "  if (o->started == 0) {",
          f"    for (i = 0; i < {no}; ++i) {{", f"      xhat[i] = {n.prec.lit(0.0)};", "    }",
          f"    xhat[{c}] = yc;", "  } else {",
          f"    for (i = 0; i < {no}; ++i) {{", f"      xm[i] = {n.prec.lit(0.0)};",
          f"      for (j = 0; j < {no}; ++j) {{",
          f"        xm[i] += (o->ad[{no} * i + j] * o->xhat[j]) + (o->b0[{no} * i + j] * "
          "o->phi_prev[j]) +",
          f"                 (o->b1[{no} * i + j] * phi[j]);", "      }", "    }",
          f"    innovation = yc - xm[{c}];",
          f"    for (i = 0; i < {no}; ++i) {{", "      xhat[i] = xm[i] + (o->l[i] * innovation);",
          "    }", "  }", "}", ""]
    return L
