"""Numerical tolerances of the test suite, stated once, with their justification.

Relative error
--------------
A value ``c`` computed by the generated C is compared with a reference ``s``
(the SymPy expression lambdified with NumPy, or an exact mathematical identity) by

    |c - s| <= PARITY_RTOL * max(|s|, m)

where ``m`` is the *rounding scale* of the expression at that point
(:func:`rounding_scale`): the first-order running error bound of evaluating the
expression tree in floating point, in units of the unit roundoff.  It is computed
node by node:

* an input (symbol) or an exactly representable constant: 0 (inputs are exact);
* ``a1 + ... + an``: ``sum(|ai| + m(ai))`` -- every term contributes its own size,
  which is what a sum with cancellation (``h + p (v_bar - h)/p``) can lose;
* ``a1 * ... * an``: ``n |v| + sum_i m(ai) prod_{j != i} (|aj| + u m(aj))``, i.e.
  ``n |v| + sum(|v / ai| m(ai))`` plus the second-order terms (u = 2^-53), which
  matter only where factors vanish (e.g. q = 0, where V1' = q1 q1' is the product
  of two rounding errors);
* ``b**k``: ``|k| |v| + |k| (|b| + u m(b))**(k-1) m(b)`` (for k < 1 -- 1/2, -1,
  ... -- with ``|b|``); for ``sqrt b`` the second term at most ``sqrt(m(b) / u)``,
  since ``|sqrt x - sqrt y| <= sqrt |x - y|``: a finite scale where b vanishes (a
  clamped radicand, ``sqrt(Max(0, W))`` at W = 0), where the first-order term is not;
* ``sin a``, ``cos a``: ``|v| + |derivative| m(a)``; ``|a|``: ``m(a)``;
* ``min``/``max``: ``m`` of the selected argument; ``sign``: 0 (tests keep the
  argument of ``sign`` far from zero, so both sides take the same branch).

So ``m >= |s|`` except at leaves, and ``max(|s|, m)`` is the size of the largest
intermediate quantities that cancel.  Where nothing cancels (products, quotients,
sums of like-signed terms) ``m`` is within a small factor of ``|s|`` and the test is
an ordinary relative-error test.  Where terms cancel -- the Lyapunov derivatives,
in which F3' = h(x) + p(x) u(x) with p u = v_bar - h of size |h| + |v_bar|, and
the tracking errors e = F(x) - r -- both the C and NumPy results carry an absolute
rounding error of order eps * m, however small the result is; dividing by |s|
alone would be dividing rounding noise by a value that can be 0.

Measured (gcc 12 -O2, x86-64; parity samples of ``tests/parity/`` as ``test_parity.py``
draws them, >= 6,000 accepted points per function, every function of both plants): the
largest ``|c - s| / max(|s|, m)`` over all functions and outputs is 1.3e-16 (1.2 u,
u = 2^-53; the ball's nested_integral_lyapunov, y1); for the Lyapunov identities of
``test_lyapunov_c.py`` it is 1.1e-17.  Divided by ``|s|`` alone the same errors
reach 8e-5 (V2' near V2' = 0) and are unbounded where ``s`` = 0 (Bezier
derivatives at the knots), so a scale is needed, and ``m`` is the one that follows
from the arithmetic.  PARITY_RTOL = 1e-12 leaves a factor ~10^4 of headroom for
other compilers, FMA contraction and libm; any real discrepancy -- a wrong
coefficient, sign, branch, saturation or parameter order -- changes the result by
a fraction of ``m`` itself and is caught: a coefficient of the generated C changed
by a relative 1e-10 fails the parity test, and
``test_parity_criterion_detects_small_error`` shows a controller off by a relative
1e-9 is flagged at > 90 % of the points.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

#: relative tolerance of C-versus-SymPy parity and of the Lyapunov identities
PARITY_RTOL = 1e-12

#: symbolic identities are exact: simplify(lhs - rhs) must be 0.  Numeric spot
#: checks of identities that are evaluated twice in double precision (NumPy only)
#: use the same definition of relative error with this tolerance.
NUMERIC_RTOL = 1e-10

#: the firmware step (generated/<stem>_fw.c) against the checked API at the same state:
#: the same law, its parameter-only terms grouped and hoisted into init (so the rounding
#: differs), relative to max(|u|, 1 V) and for z to max(|z|, 1e-3).  Measured over the
#: first 2 s of the sine on both plants, every controller (tests/test_firmware_step.py's
#: points): double 1.2e-13 (super_twisting's z; the others <= 1.1e-15), float against the
#: float checked API 5.1e-6.  The bounds leave ~100x and ~20x; a wrong state component,
#: gain or update (a missing Ts, a swapped x2 / x3) changes u by far more.
FW_PARITY_RTOL = {"double": 1e-11, "float": 1e-4}

#: unit roundoff of IEEE double, u = 2^-53
UNIT_ROUNDOFF = 2.0**-53

#: thresholds of the singular set documented in generated/maglev.h (MAGLEV_SIN_MIN,
#: MAGLEV_P_MIN); repeated here on purpose, so that a silent change is a failure
SIN_MIN = 1e-6
P_MIN = 1e-6


def relative_error(c, s, scale=0.0):
    """``|c - s| / max(|s|, scale)`` elementwise (0/0 is 0: both exactly zero)."""
    c, s = np.asarray(c, dtype=float), np.asarray(s, dtype=float)
    den = np.maximum(np.abs(s), np.asarray(scale, dtype=float))
    num = np.abs(c - s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(num == 0, 0.0, num / den)


def _exact_constant(e) -> bool:
    if e.is_Integer:
        return True
    if e.is_Rational:
        q = int(e.q)
        return q & (q - 1) == 0  # power-of-two denominator: exact in binary
    return False


def rounding_scale(expr: sp.Expr, env: dict, memo: dict | None = None):
    """Value and rounding scale ``m`` of ``expr`` at the points ``env`` (symbol -> array).

    Returns
    -------
    (value, m) : tuple of ndarrays
        ``value`` is an independent evaluation of ``expr`` (tests compare it with
        lambdify as a sanity check of this evaluator); ``m`` is defined in the
        module docstring.
    """
    memo = {} if memo is None else memo
    return _rs(sp.sympify(expr), env, memo)


def _rs(e, env, memo):
    key = e
    if key in memo:
        return memo[key]
    out = _rs_node(e, env, memo)
    memo[key] = out
    return out


def _rs_node(e, env, memo):  # noqa: C901 - one branch per SymPy node type
    n = len(next(iter(env.values())))
    zeros = np.zeros(n)
    if e.is_Symbol:
        return np.asarray(env[e], dtype=float) + zeros, zeros
    if e.is_Number or e in (sp.pi, sp.E):
        v = float(e)
        return zeros + v, zeros + (0.0 if _exact_constant(e) else abs(v))
    if isinstance(e, sp.Add):
        parts = [_rs(a, env, memo) for a in e.args]
        v = sum(p[0] for p in parts)
        m = sum(np.abs(p[0]) + p[1] for p in parts)
        return v, m
    if isinstance(e, sp.Mul):
        parts = [_rs(a, env, memo) for a in e.args]
        v = np.prod([p[0] for p in parts], axis=0)
        m = len(parts) * np.abs(v)
        for i, (_, mi) in enumerate(parts):
            # |aj| + u m(aj) bounds the computed factor: keeps the second-order term
            # u m(a) m(b), which is all that is left when both factors vanish
            others = np.prod([np.abs(p[0]) + UNIT_ROUNDOFF * p[1]
                              for j, p in enumerate(parts) if j != i], axis=0)
            # a factor without rounding (mi = 0) adds nothing, also where others is inf
            # (an unbounded limit such as u_max = inf): inf * 0 is not a bound
            with np.errstate(invalid="ignore"):
                m = m + np.where(mi == 0, 0.0, others * mi)
        return v, m
    if isinstance(e, sp.Pow):
        b, k = e.args
        vb, mb = _rs(b, env, memo)
        kf = float(k)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.power(vb, kf)
            base = np.abs(vb) + (UNIT_ROUNDOFF * mb if kf >= 1 else 0.0)
            first = abs(kf) * np.power(base, kf - 1) * mb
            if kf == 0.5:  # |sqrt x - sqrt y| <= sqrt |x - y|: bounded where b = 0
                first = np.minimum(first, np.sqrt(mb / UNIT_ROUNDOFF))
            m = abs(kf) * np.abs(v) + first
        m = np.where(mb == 0, abs(kf) * np.abs(v), m)
        return v, m
    if isinstance(e, (sp.sin, sp.cos)):
        va, ma = _rs(e.args[0], env, memo)
        if isinstance(e, sp.sin):
            v, d = np.sin(va), np.cos(va)
        else:
            v, d = np.cos(va), np.sin(va)
        return v, np.abs(v) + np.abs(d) * ma
    if isinstance(e, sp.Abs):
        va, ma = _rs(e.args[0], env, memo)
        return np.abs(va), ma
    if isinstance(e, sp.sign):
        va, _ = _rs(e.args[0], env, memo)
        return np.sign(va), zeros
    if isinstance(e, (sp.Min, sp.Max)):
        parts = [_rs(a, env, memo) for a in e.args]
        vals = np.array([p[0] for p in parts])
        ms = np.array([p[1] for p in parts])
        v = vals.min(axis=0) if isinstance(e, sp.Min) else vals.max(axis=0)
        # m of the selected argument; at (near) ties, the largest m of the tied ones
        # (equal infinities tie: inf - inf is no distance)
        with np.errstate(invalid="ignore"):
            tied = (vals == v) | (np.abs(vals - v) <= 1e-9 * np.maximum(ms, np.abs(vals)))
        m = np.where(tied, ms, 0.0).max(axis=0)
        return v, m
    if isinstance(e, sp.Piecewise):  # the branch that is selected, point by point
        v, m, done = zeros.copy(), zeros.copy(), np.zeros(n, dtype=bool)
        for expr_i, cond in e.args:
            if cond is sp.true:
                c = np.ones(n, dtype=bool)
            elif isinstance(cond, sp.core.relational.Relational):
                lhs, rhs = _rs(cond.lhs, env, memo)[0], _rs(cond.rhs, env, memo)[0]
                c = {">": lhs > rhs, ">=": lhs >= rhs, "<": lhs < rhs, "<=": lhs <= rhs}[
                    cond.rel_op]
            else:
                raise NotImplementedError(f"rounding_scale: condition {cond}")
            vi, mi = _rs(expr_i, env, memo)
            sel = c & ~done
            v, m, done = np.where(sel, vi, v), np.where(sel, mi, m), done | sel
        return v, m
    raise NotImplementedError(f"rounding_scale: unsupported node {type(e).__name__}")


def assert_close(c, s, scale, rtol=PARITY_RTOL, what=""):
    """Assert ``|c - s| <= rtol * max(|s|, scale)`` everywhere, naming the worst point."""
    err = relative_error(c, s, scale)
    bad = ~(err <= rtol)
    if bad.any():
        i = int(np.argmax(np.where(np.isfinite(err), err, math.inf)))
        raise AssertionError(
            f"{what}: {int(bad.sum())} of {err.size} values exceed rtol {rtol:g}; worst at "
            f"{np.unravel_index(i, err.shape)}: c = {np.ravel(c)[i]!r}, s = {np.ravel(s)[i]!r}, "
            f"scale = {np.ravel(np.broadcast_to(scale, np.shape(err)))[i]!r}, "
            f"error = {np.ravel(err)[i]:.3g}")


def sympy_env(spec, args, mask=slice(None)) -> dict:
    """symbol -> column of the batch argument it is read from (the spec's argument kinds)."""
    return {s: np.ascontiguousarray(a[mask, i]) for kind, a in zip(spec.arg_kinds(), args)
            for i, s in enumerate(kind.symbols)}


def assert_parity_with_sympy(lib, spec, name, args, ok_status=0):
    """Every point accepted (status ``ok_status``) and every output of the C batch call
    equal to the lambdified SymPy expression within :data:`PARITY_RTOL` of the rounding
    scale (the scale's own evaluator is checked against lambdify on the way)."""
    out, status = lib.batch(name, *args, check=False)
    assert np.all(status == ok_status), np.unique(status, return_counts=True)
    env = sympy_env(spec, args)
    syms = list(env)
    memo: dict = {}
    for j, (oname, expr) in enumerate(spec.outputs):
        with np.errstate(all="ignore"):
            s = np.broadcast_to(np.asarray(sp.lambdify(syms, expr, modules="numpy")(
                *[env[k] for k in syms]), dtype=float), (len(status),))
        value, m = rounding_scale(expr, env, memo)
        assert_close(value, s, m, what=f"{name}.{oname} evaluator vs lambdify")
        assert_close(out[:, j], s, m, what=f"{name}.{oname} C vs SymPy")
    return out, status
