"""The derived observer (:mod:`maglev_sym.symbolic.observer`), printed as C.

Four pieces: ``<h>obs_pre`` (Ad, B0, B1 and L from the plant, Ts and the bandwidth: once,
in init) and ``<h>obs_set`` (which stores them in the context), ``<h>phi`` (the known
input phi of the measurements: once per sample) and ``<h>obs_update`` (the
first-order-hold prediction and the correction by the measured chain state, written to a
new estimate: the context changes only when the whole step succeeds).  The chain's size
is the header's macro ``<H>NCHAIN``; whether the first sample has set the estimate is the
context's ``started`` (beside ``ready``, so that no struct has padding).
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
    """The typedef of the observer's part of a context (its ``started`` flag is the
    context's, beside ``ready``: no padding after the arrays)."""
    T, no = n.T, n.nchain
    return [f"#define {no} {n_chain(n)} /* the size of the observed chain */", "",
            "/* the observer of the unmeasured states (docs/FIRMWARE_STEP.md): the discrete",
            " * matrices, set by init, and the estimate of the observed chain */",
            "typedef struct {",
            f"  {T} ad[{no} * {no}]; /* exp(A Ts), row-major */",
            f"  {T} b0[{no} * {no}]; /* first-order hold: weight of phi at the previous sample */",
            f"  {T} b1[{no} * {no}]; /* ... and at this sample */",
            f"  {T} l[{no}]; /* the current estimator's gain */",
            f"  {T} xhat[{no}]; /* the estimate of the chain (" + ", ".join(
                n.plant.state[i].name for i in derive_observer(n.plant).chain) + ") */",
            f"  {T} phi_prev[{no}]; /* phi at the previous sample */",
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
    """The C of ``<h>obs_pre``, ``<h>obs_set``, ``<h>phi`` and ``<h>obs_update``."""
    T, h, no, ob = n.T, n.h, n.nchain, n.t("observer")
    c = derive_observer(n.plant).measured_chain
    sq = f"({no} * {no})"
    L = ["/* Ad, B0, B1 (row-major) and L of the observer: tlam = (Ts, lambda = exp(-bandwidth Ts)) */",
         print_kernel(_pre_function(n), f"{h}obs_pre", ["plant", "tlam"], n.prec),
         "/* the observer's matrices from the output of obs_pre */",
         f"static void {h}obs_set({ob} *obs, const {T} *mats)", "{", "  int i;",
         f"  for (i = 0; i < {sq}; ++i) {{", "    obs->ad[i] = mats[i];",
         f"    obs->b0[i] = mats[{sq} + i];", f"    obs->b1[i] = mats[(2 * {sq}) + i];", "  }",
         f"  for (i = 0; i < {no}; ++i) {{", f"    obs->l[i] = mats[(3 * {sq}) + i];", "  }", "}", "",
         "/* phi(y): the known input of the observed chain, from the measurements */",
         print_kernel(_phi_function(n), f"{h}phi", ["meas", "plant"], n.prec)]
    L += ["/* the new estimate from the measured chain state ychain and phi at this sample:",
          " * the first-order-hold prediction, then the correction (the first sample, started",
          " * == 0, sets the measured state and zero for the others) */",
          f"static void {h}obs_update(const {ob} *obs, int started, const {T} *phi, {T} ychain,",
          f"    {T} *xhat)", "{", "  int i;",
          "  if (started == 0) {",
          f"    for (i = 0; i < {no}; ++i) {{", f"      xhat[i] = {n.prec.lit(0.0)};", "    }",
          f"    xhat[{c}] = ychain;", "  } else {", f"    {T} xpred[{no}];", f"    {T} innovation;",
          f"    for (i = 0; i < {no}; ++i) {{", "      int j;", f"      xpred[i] = {n.prec.lit(0.0)};",
          f"      for (j = 0; j < {no}; ++j) {{",
          f"        xpred[i] += (obs->ad[({no} * i) + j] * obs->xhat[j]) +",
          f"                    (obs->b0[({no} * i) + j] * obs->phi_prev[j]) +",
          f"                    (obs->b1[({no} * i) + j] * phi[j]);", "      }", "    }",
          f"    innovation = ychain - xpred[{c}];",
          f"    for (i = 0; i < {no}; ++i) {{", "      xhat[i] = xpred[i] + (obs->l[i] * innovation);",
          "    }", "  }", "}", ""]
    return L
