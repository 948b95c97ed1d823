"""Float-versus-double error of the generated C, measured against a justified scale.

The scale
---------
Both variants evaluate *the same algorithm*: the CasADi SX instruction list that
``maglev_sym.codegen`` prints once with ``double`` and once with ``float``.  For
that algorithm and a given input we compute, in double precision, the first-order
**running error scale** ``m`` of every instruction (Higham, *Accuracy and Stability
of Numerical Algorithms*, 2nd ed., sec. 3.3): a computed value ``v^`` satisfies
``|v^ - v| <= u m + O(u^2)`` with ``u`` the unit roundoff, where

* input: ``m = 0`` (both variants get the *same* float-representable inputs);
  constant: ``0`` if exactly representable in float, else ``|c|``;
* ``a +- b``: ``m_a + m_b + |v|``;  ``a * b``: ``|b| m_a + |a| m_b + |v|``;
* ``a / b``: ``(m_a + |v| m_b) / |b| + |v|``;  ``a * a``: ``2 |a| m_a + |v|``;
* ``-a``, ``|a|``: ``m_a``;  ``a + a``: ``2 m_a`` (exact);
* ``sqrt a``: ``min(m_a / (2 |v|), sqrt(m_a / u)) + |v|`` (correctly rounded; the second
  term from ``|sqrt x - sqrt y| <= sqrt |x - y|`` bounds it where the radicand vanishes);
* ``sin a``, ``cos a``: ``|a'| m_a + 2 |v|`` (libm within 1 ulp <= 2 u |v|);
* ``fmin``, ``fmax``: ``max(m_a, m_b)`` (continuous, 1-Lipschitz);
* ``sign a``: 0, *unless* ``|a| <= 4 u m_a``: then the two variants may take
  different branches of the discontinuity and the point is reported as
  *branch-ambiguous* (not an error: the function itself jumps there);
* ``a < b``, ``a <= b``, ``a == b``, ``a != b``, ``!a``: a 0/1 flag with ``m = 0``,
  branch-ambiguous when ``|a - b| <= 4 u (m_a + m_b)`` (and ``m_a + m_b > 0``: on
  inputs both variants see the same values, so the same branch);
* ``c ? a : 0`` (CasADi ``if_else_zero``, the voltage limit of the fused stage
  functions ``stage_*``, ``umax > 0``): ``m_a`` where ``c`` holds, else 0 (the stages now
  clip with fmin/fmax, umax = +inf for none).

So ``m`` is the size of everything the algorithm rounds, weighted by how much each
rounding moves the result.  Where nothing cancels ``m`` is a small multiple of
``|f|``; where terms cancel (``u = (v_bar - h) / p``, the Lyapunov derivatives, the
tracking errors) ``m`` stays the size of the cancelling terms while ``|f|`` can be
0, and dividing by ``p`` multiplies both by ``1 / |p|``.  The float error is
therefore stated as

    ratio = |f_float - f_double| / (u_float * m),     u_float = 2^-24,

and the documented bound is ``ratio <= 1`` (the first-order bound itself; the
double result's own error, ``2^-53 m``, is negligible).  The condition number
``kappa = m / |f|`` converts it to an ordinary relative error
``|f_float - f_double| / |f_double| <= kappa 2^-24``; the report gives ``kappa``
along the paper's closed-loop trajectories, where it is small.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from ..codegen.functions import function_specs
from ..codegen.sympy_to_casadi import build_casadi_function
from ..runtime.bindings import load_library
from ..spec.status import Status
from . import api

__all__ = ["U_FLOAT", "RATIO_BOUND", "Kernel", "kernels", "running_error", "compare",
           "explain_status", "libraries", "to_float_inputs", "Comparison"]

#: unit roundoff of IEEE single precision
U_FLOAT = 2.0**-24
#: documented bound of |f_float - f_double| / (U_FLOAT m)
RATIO_BOUND = 1.0
#: a sign() argument within this many u m of zero is branch-ambiguous
SIGN_GUARD = 4.0
#: libm error in units of u |v| (1 ulp <= 2 u |v|)
LIBM = {"SIN": 2.0, "COS": 2.0}



@dataclass
class Kernel:
    """The CasADi algorithm printed into ``maglev_k_<name>`` (both precisions)."""

    name: str
    fn: object  # casadi.Function
    n_out: int
    arg_lengths: list[int]
    outputs: list[str]
    aux: list[str]
    checks: list[str]


@cache
def kernels() -> dict[str, Kernel]:
    """``{name: Kernel}`` of every generated function (runs the derivation, ~4 s)."""
    out = {}
    for s in function_specs():
        f = build_casadi_function(s)
        out[s.name] = Kernel(s.name, f, s.n_out, [len(k.symbols) for k in s.arg_kinds()],
                             [n for n, _ in s.outputs], [n for n, _ in s.aux], list(s.checks))
    return out


@cache
def _ops():
    import casadi as ca

    return {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}


def _unary(op, a, ma, u):
    """(value, m) of the one-argument operations."""
    if op == "ASSIGN":
        return a, ma
    if op == "TWICE":
        return a + a, 2.0 * ma
    if op == "NEG":
        return -a, ma
    if op == "FABS":
        return np.abs(a), ma
    if op == "SQ":
        v = a * a
        return v, 2.0 * np.abs(a) * ma + u * ma * ma + np.abs(v)
    if op == "INV":
        v = 1.0 / a
        return v, np.abs(v) * ma / np.maximum(np.abs(a) - u * ma, 0.0) + np.abs(v)
    if op == "SQRT":
        v = np.sqrt(a)
        lo = np.sqrt(np.maximum(a - u * ma, 0.0))
        # |sqrt x - sqrt y| <= sqrt |x - y|: finite where the radicand vanishes (a clamped
        # sqrt(max(0, W)), where the first-order term is unbounded)
        first = np.minimum(ma / (np.abs(v) + lo), np.sqrt(ma / u))
        return v, np.where(ma == 0, 0.0, first) + np.abs(v)
    if op == "SIN":
        v = np.sin(a)
        return v, np.abs(np.cos(a)) * ma + 0.5 * u * ma * ma + LIBM["SIN"] * np.abs(v)
    if op == "COS":
        v = np.cos(a)
        return v, np.abs(np.sin(a)) * ma + 0.5 * u * ma * ma + LIBM["COS"] * np.abs(v)
    raise NotImplementedError(f"running error of OP_{op}")


def _binary(op, a, ma, b, mb, u):
    """(value, m) of the two-argument arithmetic."""
    if op == "ADD":
        v = a + b
        return v, ma + mb + np.abs(v)
    if op == "SUB":
        v = a - b
        return v, ma + mb + np.abs(v)
    if op == "MUL":
        v = a * b
        return v, np.abs(b) * ma + np.abs(a) * mb + u * ma * mb + np.abs(v)
    if op == "DIV":
        v = a / b
        return v, (ma + np.abs(v) * mb) / np.maximum(np.abs(b) - u * mb, 0.0) + np.abs(v)
    if op in ("FMIN", "FMAX"):
        return (np.minimum(a, b) if op == "FMIN" else np.maximum(a, b)), np.maximum(ma, mb)
    raise NotImplementedError(f"running error of OP_{op}")


_COMPARE = {"LT": np.less, "LE": np.less_equal, "EQ": np.equal, "NE": np.not_equal}


def _branching(op, a, ma, b, mb, amb):
    """(value, m) of the flags and selections; marks branch-ambiguous points in ``amb``."""
    zero = np.zeros(len(amb))
    if op == "SIGN":
        amb |= np.abs(a) <= SIGN_GUARD * U_FLOAT * ma
        return np.sign(a), zero
    if op in _COMPARE:
        mab = ma + mb
        amb |= (mab > 0) & (np.abs(a - b) <= SIGN_GUARD * U_FLOAT * mab)
        return _COMPARE[op](a, b).astype(float), zero
    if op == "NOT":
        return (a == 0).astype(float), zero
    if op == "IF_ELSE_ZERO":
        return np.where(a != 0, b, 0.0), np.where(a != 0, mb, 0.0)
    raise NotImplementedError(f"running error of OP_{op}")


_BRANCHING = {"SIGN", "NOT", "IF_ELSE_ZERO", *_COMPARE}
_BINARY = {"ADD", "SUB", "MUL", "DIV", "FMIN", "FMAX"}


def running_error(kernel: Kernel, inputs: list[np.ndarray], with_aux: bool = False):
    """Evaluate the kernel's algorithm in double at n points with its running error scale.

    Parameters
    ----------
    inputs : list of (n, len) arrays, one per argument (float-representable values).

    Returns
    -------
    value, m : (n, n_out) arrays (the public outputs; with ``with_aux`` also the
        wrapper-only outputs p / Wm after them)
    ambiguous : (n,) bool, a ``sign`` argument is within rounding of 0
    """
    f = kernel.fn
    ops = _ops()
    n = inputs[0].shape[0]
    w = [None] * f.sz_w()
    mw = [None] * f.sz_w()
    n_all = f.size1_out(0)
    val = np.zeros((n, n_all))
    mm = np.zeros((n, n_all))
    amb = np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(f.n_instructions()):
            op = ops[f.instruction_id(k)]
            i_in = f.instruction_input(k)
            i_out = f.instruction_output(k)
            if op == "INPUT":
                w[i_out[0]] = np.asarray(inputs[i_in[0]][:, i_in[1]], dtype=float)
                mw[i_out[0]] = np.zeros(n)
                continue
            if op == "OUTPUT":
                val[:, i_out[1]] = w[i_in[0]]
                mm[:, i_out[1]] = mw[i_in[0]]
                continue
            if op == "CONST":
                c = f.instruction_constant(k)
                v, m = np.full(n, c), np.full(n, 0.0 if float(np.float32(c)) == c else abs(c))
            elif op in _BINARY or op in _BRANCHING:
                a, ma, b, mb = w[i_in[0]], mw[i_in[0]], None, None
                if len(i_in) > 1:
                    b, mb = w[i_in[1]], mw[i_in[1]]
                v, m = (_binary(op, a, ma, b, mb, U_FLOAT) if op in _BINARY
                        else _branching(op, a, ma, b, mb, amb))
            else:
                v, m = _unary(op, w[i_in[0]], mw[i_in[0]], U_FLOAT)
            w[i_out[0]], mw[i_out[0]] = v, m
    k = n_all if with_aux else kernel.n_out
    return val[:, :k], mm[:, :k], amb


@cache
def libraries():
    """The double and the float library of the default plant (loaded once)."""
    return load_library(precision="double"), load_library(precision="float")


@dataclass
class Comparison:
    """Float-versus-double comparison of one function on one point set."""

    name: str
    set_name: str
    n: int
    n_ok: int  # both variants returned MAGLEV_OK and no branch ambiguity
    n_status_differs: int  # float and double statuses differ
    n_status_unexplained: int  # ... and not at a threshold within rounding (see explain_status)
    n_ambiguous: int
    max_ratio: float  # max |f32 - f64| / (u m)
    p99_ratio: float
    max_rel: float  # max |f32 - f64| / |f64| over outputs with |f64| > 0
    max_kappa: float  # max m / |f64| (condition number) over the same outputs
    max_abs: float
    evaluator_dev: float  # max |value - f64| / (2^-50 m + tiny): sanity of the evaluator
    ratios: np.ndarray | None = None


THRESHOLD_GUARD = 4.0


def explain_status(k: Kernel, xd, st_f, st_d, val_all, m_all) -> np.ndarray:
    """Status differences that are decisions on a quantity within rounding of its threshold.

    * SINGULAR: ``| |gap| - <PREFIX>SIN_MIN |`` within 4 u max(m, |gap|) of the kernel's
      gap output (sinf is within 1 ulp);
    * LOW_GAIN: ``| |p| - <PREFIX>P_MIN |`` within 4 u m_p;
    * DOMAIN: the radicand ``Wm`` within 4 u m_Wm of 0;
    * OVERFLOW: a public output or aux within 4 u m of the float overflow threshold.

    The thresholds are the plant's (``Plant.thresholds``), the codes the status table's.
    """
    gap_min, p_min = (t.value for t in api.plant().thresholds())
    n = len(st_f)
    out = np.zeros(n, dtype=bool)
    pair = np.stack([st_f, st_d], axis=1)
    g = THRESHOLD_GUARD * U_FLOAT
    with np.errstate(all="ignore"):
        for i, name in enumerate(k.aux):
            v, m = val_all[:, k.n_out + i], m_all[:, k.n_out + i]
            if name == "gap":
                out |= (pair == Status.ERR_SINGULAR).any(axis=1) & (
                    np.abs(np.abs(v) - gap_min) <= g * np.maximum(m, np.abs(v)))
            if name == "p":
                out |= (pair == Status.ERR_LOW_GAIN).any(axis=1) & (
                    np.abs(np.abs(v) - p_min) <= g * m)
            if name == "Wm":
                out |= (pair == Status.ERR_DOMAIN).any(axis=1) & (np.abs(v) <= g * m)
        big = np.max(np.abs(val_all) + g * m_all, axis=1) >= float(np.finfo(np.float32).max)
        out |= (pair == Status.ERR_OVERFLOW).any(axis=1) & big
    return out


def to_float_inputs(inputs):
    """Round every input to float32 (the values both variants then see exactly)."""
    return [np.asarray(a, dtype=np.float32) for a in inputs]


def compare(name: str, inputs, set_name: str = "", keep: bool = False) -> Comparison:
    """Evaluate ``maglev_<name>`` and ``maglevf_<name>`` on the same float inputs."""
    ld, lf = libraries()
    xf = to_float_inputs(inputs)
    xd = [a.astype(np.float64) for a in xf]
    out_f, st_f = lf.batch(name, *xf, check=False)
    out_d, st_d = ld.batch(name, *xd, check=False)
    k = kernels()[name]
    n = max(a.shape[0] for a in xd)
    xd = [np.broadcast_to(a, (n, a.shape[1])) if a.shape[0] == 1 else a for a in xd]
    val_all, m_all, amb = running_error(k, xd, with_aux=True)
    val, m = val_all[:, :k.n_out], m_all[:, :k.n_out]
    differs = st_f != st_d
    explained = explain_status(k, xd, st_f, st_d, val_all, m_all)
    ok = (st_f == 0) & (st_d == 0) & ~amb
    of, od = out_f[ok].astype(np.float64), out_d[ok]
    mo, vo = m[ok], val[ok]
    err = np.abs(of - od)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(err == 0, 0.0, err / (U_FLOAT * mo))
        nz = np.abs(od) > 0
        rel = np.where(nz, err / np.where(nz, np.abs(od), 1.0), 0.0)
        kappa = np.where(nz, mo / np.where(nz, np.abs(od), 1.0), 0.0)
        dev = np.abs(vo - od) / (2.0**-50 * mo + 1e-300)
    flat = ratio.reshape(-1)
    return Comparison(
        name=name, set_name=set_name, n=n, n_ok=int(ok.sum()),
        n_status_differs=int(differs.sum()),
        n_status_unexplained=int((differs & ~explained).sum()), n_ambiguous=int(amb.sum()),
        max_ratio=float(flat.max()) if flat.size else 0.0,
        p99_ratio=float(np.quantile(flat, 0.99)) if flat.size else 0.0,
        max_rel=float(rel.max()) if rel.size else 0.0,
        max_kappa=float(kappa.max()) if kappa.size else 0.0,
        max_abs=float(err.max()) if err.size else 0.0,
        evaluator_dev=float(dev.max()) if dev.size else 0.0,
        ratios=ratio if keep else None,
    )
