"""The checker of the printed equations (maglev_sym.paper.checker, .check, .check_report).

* it is able to fail: a deliberately wrong printed equation (p with a factor 3, a
  claim on a too large region) is flagged, the correct one passes;
* the default checks give exactly the expected verdicts (discrepancies on (4),
  (5) text, (7) p, (8), (19), (25), (26), (27), (29); agreement elsewhere);
* docs/paper-check.md is the report of the current checks (not stale).
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from maglev_sym.paper import check as paper_check
from maglev_sym.paper import check_report, checker
from maglev_sym.paper import names as flatness
from maglev_sym.paper import printed as paper
from maglev_sym.paper.names import L

REPO = Path(__file__).resolve().parents[1]
REPORT = REPO / "docs" / "paper-check.md"

F1, F2, F3 = flatness.F1s, flatness.F2s, flatness.F3s
q1, q2, q3 = paper.q1, paper.q2, paper.q3
K, alpha, beta = paper.K, paper.alpha, paper.beta

EXPECTED_DISCREPANCIES = {"(4)", "(5) text", "(7) p", "(8)", "(19)", "(25)", "(26)", "(27)",
                          "(29)"}
EXPECTED_AGREEMENT = {"(1)", "(2)", "(3)", "(5)", "(7) h", "(14)", "(16)", "(18)", "(20)",
                      "(21)", "(22)", "(23)", "(24)", "(28)", "(31)", "(32)", "(32) text",
                      "(33) v_sm", "(33) sigma"}
DEFINITIONS = {"(13)"}


@pytest.fixture(scope="module")
def results():
    """All default checks, run once (about 15 s)."""
    return paper_check.run_checks()


@pytest.fixture(scope="module")
def by_eq(results):
    return {r.eq: r for r in results}


def _p_corrected():
    """p(F) = 2 sqrt(alpha1) sqrt(F3 + alpha2 cos F1) / (L |sin F1|), x3 >= 0 (hand-written)."""
    W = F3 + paper.alpha2 * sp.cos(F1)
    return 2 * sp.sqrt(paper.alpha1) * sp.sqrt(W) / (L * sp.Abs(sp.sin(F1)))


def _points(n=400, seed=1):
    return paper_check.sample_admissible(np.random.default_rng(seed), n)


# ------------------------------------------------------------------- the checker can fail
def test_check_expression_flags_p_with_a_factor_3():
    res = checker.check_expression(3 * _p_corrected(), flatness.p_flat(1), _points(),
                                       eq="(7) p", title="p times 3")
    assert res.verdict == "differs"
    assert not res.ok
    assert res.max_residual == pytest.approx(2.0, rel=1e-6)  # |3p - p| / |p|
    assert res.counterexample and "F1" in res.counterexample
    assert res.residual


def test_check_expression_passes_the_correct_p():
    res = checker.check_expression(_p_corrected(), flatness.p_flat(1), _points())
    assert res.verdict == "equal", res
    assert res.ok
    assert res.max_residual <= checker.REL_TOL


def test_check_expression_flags_a_relative_error_of_1e_6():
    """The numeric comparison alone (symbolic is inconclusive) catches a 1e-6 error."""
    wrong = _p_corrected() * (1 + sp.Float(1e-6) * sp.cos(F2) ** 2)
    res = checker.check_expression(wrong, flatness.p_flat(1), _points())
    assert res.verdict == "differs"


def test_check_expression_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="components"):
        checker.check_expression(sp.Matrix([F1, F2]), sp.Matrix([F1]), _points())


def test_check_objects_wrong_and_correct():
    """Check objects through run_check: printed p with a factor 3 vs correct; a claim on a
    too large region ("V3' < 0 for |q3| >= alpha K / 2") vs the correct region."""
    adm = paper_check.sample_admissible
    wrong = checker.Check("(w)", "p x3", "expr", lambda: 3 * _p_corrected(),
                              lambda: flatness.p_flat(1), adm)
    right = checker.Check("(r)", "p", "expr", _p_corrected, lambda: flatness.p_flat(1), adm)
    assert checker.run_check(wrong).verdict == "differs"
    assert checker.run_check(right).verdict == "equal"

    V3dot = -q3**2 - q3 * K * paper.sigma((q2 + paper.sigma(q1, beta)) / K, alpha)

    def sampler(rng, n):
        pts = paper_check.sample_chain(rng, n)
        pts[q3] = pts[alpha] * pts[K] * rng.uniform(0.5, 3.0, n) * rng.choice([-1.0, 1.0], n)
        return pts

    correct_claim = (sp.Abs(q3) > alpha * K, V3dot)
    too_large = checker.Check("(c1)", "claim", "claim",
                                  lambda: (sp.Abs(q3) >= alpha * K / 2, V3dot),
                                  lambda: correct_claim, sampler)
    right_claim = checker.Check("(c2)", "claim", "claim", lambda: correct_claim,
                                    lambda: correct_claim, sampler)
    assert checker.run_check(too_large).verdict == "claim fails"
    assert checker.run_check(right_claim).verdict == "claim holds"


def test_run_check_is_reproducible():
    c = {c.eq: c for c in paper_check.default_checks()}["(19)"]
    a, b = checker.run_check(c), checker.run_check(c)
    assert (a.verdict, a.max_residual, a.counterexample) == (b.verdict, b.max_residual,
                                                             b.counterexample)


# ------------------------------------------------------------------- the default checks
def test_default_checks_cover_exactly_the_expected_equations(by_eq):
    assert set(by_eq) == EXPECTED_DISCREPANCIES | EXPECTED_AGREEMENT | DEFINITIONS


def test_default_checks_report_exactly_the_expected_discrepancies(results):
    bad = {r.eq for r in results if not r.ok}
    assert bad == EXPECTED_DISCREPANCIES, {r.eq: r.verdict for r in results}


@pytest.mark.parametrize("eq", sorted(EXPECTED_AGREEMENT))
def test_equal_equations(by_eq, eq):
    r = by_eq[eq]
    expected = "claim holds" if r.kind == "claim" else "equal"
    assert r.verdict == expected, r
    if r.kind == "expr":
        assert r.max_residual <= checker.REL_TOL
        assert r.symbolic in ("zero", "inconclusive")
        assert not r.counterexample


def test_definition_13(by_eq):
    r = by_eq["(13)"]
    assert r.verdict == "definition" and r.residual == "det = 1"


@pytest.mark.parametrize("eq", ["(4)", "(7) p", "(8)"])
def test_alpha1_in_the_root_is_flagged(by_eq, eq):
    """(4), (7) p and (8) print alpha1 instead of alpha2 under the root of p: large
    residuals, and the printed form is undefined (NaN) where the derived one is finite."""
    r = by_eq[eq]
    assert r.verdict == "differs" and r.symbolic != "zero"
    assert r.max_residual > 0.1
    assert "undefined (NaN)" in r.residual
    assert r.counterexample


def test_singular_set_text_is_flagged(by_eq):
    r = by_eq["(5) text"]
    assert r.verdict == "differs" and r.kind == "zero_set"
    assert "not in the printed set and in the derived set" in r.residual


def test_claim_19_fails_on_its_boundary(by_eq):
    """(19): V3' = 0 at |q3| = alpha K with the outer saturation opposing q3."""
    r = by_eq["(19)"]
    assert r.verdict == "claim fails"
    assert r.max_residual == 0.0  # the quantity claimed < 0 is exactly 0 there
    cx = r.counterexample
    assert abs(cx["q3"]) == pytest.approx(cx["alpha"] * cx["K"], rel=1e-12)
    assert "corrected claim holds" in r.residual


@pytest.mark.parametrize("eq", ["(25)", "(26)", "(27)"])
def test_predicates_flagged(by_eq, eq):
    r = by_eq[eq]
    assert r.verdict == "differs" and r.kind == "predicate"
    assert r.counterexample


def test_predicate_27_fails_everywhere(by_eq):
    """(27) alpha = 2 lambda, beta = lambda makes the printed (26) alpha > 2 beta false."""
    assert "(100% of samples disagree)" in by_eq["(27)"].residual


def test_closed_loop_29_second_row_is_wrong(by_eq):
    """(29) prints q2' = -q2 - q3; (14) with (28) gives q2' = q3 + v = -q1 - q2."""
    r = by_eq["(29)"]
    assert r.verdict == "differs"
    assert r.residual == "component 2: q1 - q3"


# ------------------------------------------------------------------- the committed report
def test_committed_report_is_not_stale(results):
    fresh = check_report.report_markdown(results)
    assert REPORT.exists(), \
        "docs/paper-check.md missing: run `maglev-sym check-paper --out docs/paper-check.md`"
    committed = REPORT.read_text(encoding="utf-8")
    if committed != fresh:
        diff = "".join(difflib.unified_diff(
            committed.splitlines(keepends=True), fresh.splitlines(keepends=True),
            "docs/paper-check.md (committed)", "report_markdown(run_checks())"))
        pytest.fail("docs/paper-check.md is stale; run `maglev-sym check-paper --out docs/paper-check.md`:\n"
                    + diff)


def test_report_lists_every_check_once_and_has_no_timestamp(results):
    text = check_report.report_markdown(results)
    rows = [ln for ln in text.splitlines() if ln.startswith("| (")]
    assert len(rows) == len(results)
    assert f"{len(results)} checks, {len(EXPECTED_DISCREPANCIES)} discrepancies." in text
    assert not re.search(r"\d{4}-\d{2}-\d{2}|\d{1,2}:\d{2}:\d{2}", text)
