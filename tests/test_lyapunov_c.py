"""Lyapunov decrease of Section 3, evaluated through the compiled C (maglev_nested_lyapunov).

The C function returns q1, q2, q3, V1, V2, V3, V, V1', V2', V3', V' where q are the
scaled coordinates q = T diag(1, 1/omega, 1/omega^2) e of (13) (q = T e for
omega = 1) and the derivatives are taken with respect to real time t along the
*true* closed loop: plant (1), linearizing input (8), feedforward (10) and the
nested saturation (16) -- the C never sees the integrator chain (14) itself.

What is proved (exact mathematics; the tests check each statement at
hypothesis-generated points, to PARITY_RTOL relative to the rounding scale of
the C expression, see tolerances.py):

With s = omega t, the errors obey e''' = v, and the scaled coordinates obey
dq/dt = omega (q2 + q3 + w, q3 + w, w) with w = v / omega^3 =
-q3 - K sat_alpha((q2 + sat_beta(q1)) / K), i.e. (14) in the time s.  Hence,
writing S = K sat_alpha((q2 + sat_beta(q1)) / K) (so |S| <= alpha K):

(a) V3' = omega q3 w = -omega (q3^2 + q3 S) <= -omega |q3| (|q3| - alpha K):
    V3' < 0 wherever |q3| > alpha K.
(b) V2' = omega q2 (q3 + w) = -omega q2 S.  If |q2| > beta then
    q2 + sat_beta(q1) has the sign of q2 and modulus >= |q2| - beta, so
    V2' <= -omega |q2| min(alpha K, |q2| - beta) < 0.  (Sampled with
    |q2| >= beta (1 + 1e-3) so that the bound exceeds the rounding tolerance.)
(c) If |q2| <= beta and alpha K >= 2 beta (the corrected (26)), the outer
    saturation is inactive, w = -q3 - q2 - sat_beta(q1) (22), q1' = -omega sat_beta(q1)
    (23), and V1' = -omega q1 sat_beta(q1) < 0 for q1 != 0 (24).
(d) If |q1| <= beta and |q2 + q1| <= alpha K (no saturation active),
    w = -q1 - q2 - q3 (28), dq/dt = omega (-q1, -q1 - q2, -q1 - q2 - q3) and
    V' = -omega q^T M q with M of (32); M is positive definite (eigenvalues
    1/2, 1/2, 2), so V' <= -omega |q|^2 / 2.

Points are constructed directly in each region: choose q (and the gains), set
e = diag(1, omega, omega^2) T^-1 q and the reference r = F(x) - e.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sampling import PAPER_PLANT, e_from_q, reference_for_errors
from tolerances import PARITY_RTOL, relative_error, rounding_scale

from maglev_sym.paper import printed as paper

OUT = ["q1", "q2", "q3", "V1", "V2", "V3", "V", "V1dot", "V2dot", "V3dot", "Vdot"]
#: M of (32), written out
M = np.array([[1.0, 0.5, 0.5], [0.5, 1.0, 0.5], [0.5, 0.5, 1.0]])

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])

sign = st.sampled_from([-1.0, 1.0])


@st.composite
def base_point(draw):
    """State, plant, gains (alpha K >= 2 beta, a share exactly on the boundary), r3."""
    x1 = draw(sign) * draw(st.floats(0.05, 1.4))
    x2 = draw(st.floats(-3.0, 3.0))
    x3 = draw(sign) * draw(st.floats(0.05, 10.0))
    plant = PAPER_PLANT * np.array(draw(st.lists(st.floats(0.5, 2.0), min_size=8, max_size=8)))
    K = draw(st.floats(0.2, 5.0))
    beta = draw(st.floats(0.1, 3.0))
    f = draw(st.one_of(st.just(1.0), st.floats(1.0, 3.0)))
    omega = draw(st.floats(0.5, 4.0))
    return {"x": np.array([x1, x2, x3]), "plant": plant,
            "gains": np.array([K, 2.0 * beta * f / K, beta, omega]),
            "r3": draw(st.floats(-20.0, 20.0))}


def _sat(s, m):
    return min(max(s, -m), m)


@pytest.fixture(scope="module")
def lyap_exprs(specs):
    spec = specs["nested_lyapunov"]
    assert [n for n, _ in spec.outputs] == OUT
    syms = [s for k in spec.arg_kinds() for s in k.symbols]
    return dict(spec.outputs), spec.arg_kinds(), syms


def _evaluate(lib, lyap_exprs, pt, q, names):
    """Call the C at the point whose scaled coordinates are q; return the output dict
    and the rounding scale of each requested output expression."""
    exprs, kinds, _ = lyap_exprs
    omega = pt["gains"][3]
    e = e_from_q(np.asarray(q)[None], np.array([omega]))
    ref = reference_for_errors(pt["x"][None], pt["plant"][None], e, np.array([pt["r3"]]))[0]
    out = lib.call("nested_lyapunov", pt["x"], ref, pt["plant"], pt["gains"])
    vals = dict(zip(OUT, out))
    env = {}
    for kind, a in zip(kinds, (pt["x"], ref, pt["plant"], pt["gains"])):
        for s, v in zip(kind.symbols, a):
            env[s] = np.array([v])
    memo = {}
    scale = {n: float(rounding_scale(exprs[n], env, memo)[1][0]) for n in names}
    return vals, scale


def _close(c, expected, scale):
    return relative_error(c, expected, scale) <= PARITY_RTOL


def _check_q(vals, q, scale):
    for k in range(3):
        name = f"q{k + 1}"
        assert _close(vals[name], q[k], scale[name]), (name, vals[name], q[k], scale[name])


@SETTINGS
@given(pt=base_point(), u=st.floats(-5.0, 5.0), w=st.floats(-5.0, 5.0), s3=sign,
       delta=st.one_of(st.floats(1e-3, 1e-2), st.floats(1e-2, 3.0)))
def test_V3dot_negative_where_abs_q3_exceeds_alpha_K(lib, lyap_exprs, pt, u, w, s3, delta):
    """(a): V3' = -omega (q3^2 + q3 S) <= -omega |q3| (|q3| - alpha K) < 0."""
    K, alpha, beta, omega = pt["gains"]
    q = np.array([u * beta, w * alpha * K, s3 * alpha * K * (1 + delta)])
    vals, scale = _evaluate(lib, lyap_exprs, pt, q, ["q1", "q2", "q3", "V3dot"])
    _check_q(vals, q, scale)
    q1, q2, q3 = vals["q1"], vals["q2"], vals["q3"]
    S = K * _sat((q2 + _sat(q1, beta)) / K, alpha)
    exact = -omega * (q3**2 + q3 * S)
    tol = PARITY_RTOL * max(abs(exact), scale["V3dot"])
    assert abs(vals["V3dot"] - exact) <= tol
    bound = -omega * abs(q3) * (abs(q3) - alpha * K)
    assert bound < -tol  # the margin delta makes the claim decidable in floating point
    assert vals["V3dot"] <= bound + tol
    assert vals["V3dot"] < 0


@SETTINGS
@given(pt=base_point(), u=st.floats(-10.0, 10.0), z=st.floats(-10.0, 10.0), s2=sign,
       delta=st.one_of(st.floats(1e-3, 1e-2), st.floats(1e-2, 5.0)))
def test_V2dot_negative_where_abs_q2_exceeds_beta(lib, lyap_exprs, pt, u, z, s2, delta):
    """(b): |q2| >= beta (1 + delta) => V2' = -omega q2 S <= -omega |q2| min(alpha K, |q2| - beta)."""
    K, alpha, beta, omega = pt["gains"]
    q = np.array([u * beta, s2 * beta * (1 + delta), z])
    vals, scale = _evaluate(lib, lyap_exprs, pt, q, ["q1", "q2", "q3", "V2dot"])
    _check_q(vals, q, scale)
    q1, q2 = vals["q1"], vals["q2"]
    S = K * _sat((q2 + _sat(q1, beta)) / K, alpha)
    exact = -omega * q2 * S
    tol = PARITY_RTOL * max(abs(exact), scale["V2dot"])
    assert abs(vals["V2dot"] - exact) <= tol
    bound = -omega * abs(q2) * min(alpha * K, abs(q2) - beta)
    assert bound < -tol
    assert vals["V2dot"] <= bound + tol
    assert vals["V2dot"] < 0


@SETTINGS
@given(pt=base_point(), u=st.floats(-10.0, 10.0).filter(lambda a: abs(a) >= 1e-3),
       w=st.floats(-1.0, 1.0), z=st.floats(-10.0, 10.0))
def test_V1dot_negative_once_abs_q2_within_beta(lib, lyap_exprs, pt, u, w, z):
    """(c): |q2| <= beta, alpha K >= 2 beta => V1' = -omega q1 sat_beta(q1) < 0 (q1 != 0)."""
    K, alpha, beta, omega = pt["gains"]
    q = np.array([u * beta, w * beta, z])
    vals, scale = _evaluate(lib, lyap_exprs, pt, q, ["q1", "q2", "q3", "V1dot"])
    _check_q(vals, q, scale)
    q1 = vals["q1"]
    exact = -omega * q1 * _sat(q1, beta)
    tol = PARITY_RTOL * max(abs(exact), scale["V1dot"])
    assert abs(vals["V1dot"] - exact) <= tol
    assert exact < -tol
    assert vals["V1dot"] < 0


@SETTINGS
@given(pt=base_point(), u=st.floats(-1.0, 1.0), w=st.floats(-1.0, 1.0),
       z=st.floats(-10.0, 10.0))
def test_Vdot_is_minus_omega_qMq_in_the_unsaturated_region(lib, lyap_exprs, pt, u, w, z):
    """(d): |q1| <= beta, |q2 + q1| <= alpha K => V' = -omega q^T M q (and each V_k')."""
    K, alpha, beta, omega = pt["gains"]
    q1 = u * beta
    q = np.array([q1, w * alpha * K - q1, z])
    names = ["q1", "q2", "q3", "V1", "V2", "V3", "V", "V1dot", "V2dot", "V3dot", "Vdot"]
    vals, scale = _evaluate(lib, lyap_exprs, pt, q, names)
    _check_q(vals, q, scale)
    qc = np.array([vals["q1"], vals["q2"], vals["q3"]])
    expected = {
        "V1": qc[0] ** 2 / 2, "V2": qc[1] ** 2 / 2, "V3": qc[2] ** 2 / 2, "V": qc @ qc / 2,
        "V1dot": -omega * qc[0] ** 2,
        "V2dot": -omega * qc[1] * (qc[0] + qc[1]),
        "V3dot": -omega * qc[2] * (qc[0] + qc[1] + qc[2]),
        "Vdot": -omega * qc @ M @ qc,
    }
    for name, ex in expected.items():
        assert _close(vals[name], ex, scale[name]), (name, vals[name], ex, scale[name])
    # negative definite: V' <= -omega lambda_min(M) |q|^2 = -omega |q|^2 / 2
    tol = PARITY_RTOL * max(abs(expected["Vdot"]), scale["Vdot"])
    assert vals["Vdot"] <= -omega * (qc @ qc) / 2 + tol


def test_M_of_32_is_positive_definite():
    """M (32) = the printed matrix; eigenvalues 1/2, 1/2, 2 (lambda_min = 1/2 as printed)."""
    assert np.array_equal(np.array(paper.eq32_M(), dtype=float), M)
    ev = np.linalg.eigvalsh(M)
    np.testing.assert_allclose(ev, [0.5, 0.5, 2.0], rtol=1e-14)
    assert ev.min() > 0
    np.linalg.cholesky(M)  # raises if not positive definite


def test_lyapunov_regions_are_not_vacuous(lib, lyap_exprs):
    """Negative control: outside its region each claim can fail, so the region matters.
    At |q3| = alpha K / 2 with the outer saturation opposing q3, V3' > 0; with
    |q2| < beta but q1 large, V2' > 0 is possible."""
    pt = {"x": np.array([0.4, 0.2, 3.0]), "plant": PAPER_PLANT,
          "gains": np.array([1.0, 3.0, 1.5, 1.0]), "r3": 0.0}
    vals, _ = _evaluate(lib, lyap_exprs, pt, [0.0, -10.0, 1.5], ["V3dot"])
    assert vals["V3dot"] > 0  # -(q3^2 + q3 * (-3)) = -(2.25 - 4.5) > 0
    vals, _ = _evaluate(lib, lyap_exprs, pt, [-5.0, 1.0, 0.0], ["V2dot"])
    assert vals["V2dot"] > 0  # -q2 * sat(1 - 1.5) = 0.5 > 0
