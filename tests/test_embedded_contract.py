"""The embedded checks check what they claim (issue 15, item 5): the static-analysis
allow-list is per site with pinned counts and true reasons, and the PIL run judges the
error paths it runs on the target.  No analyser or QEMU is needed: the logic is fed
synthetic findings / firmware output, and the reasons are checked on generated/.
"""

from __future__ import annotations

import re
from pathlib import Path

from maglev_sym.embedded import cases, pil_errors
from maglev_sym.embedded.static_analysis import ALLOWED, AnalysisResult, Finding, site_of
from maglev_sym.spec.status import Status

GEN = Path(__file__).resolve().parents[1] / "generated"
KEY = ("clang-tidy", "readability-identifier-length")


def _finding(function: str, file: str = "maglev.c") -> Finding:
    return Finding(KEY[0], KEY[1], file, 10, "variable name 'w1' is too short", "  w1 = 2.0;",
                   function)


def _explained(findings, pinned):
    res = AnalysisResult(findings=findings)
    res.explain(pinned)
    return res


def test_pinned_count_at_an_allowed_site_passes():
    """Control: the pinned number of findings at an allowed site is explained."""
    res = _explained([_finding("maglev_k_nested")] * 2, {KEY: {"maglev.c:maglev_k_nested": 2}})
    assert res.passed and not res.unexplained


def test_one_more_violation_at_an_allowed_site_fails():
    """Kills the allow-list keyed by rule only: a new violation of an allowed rule at an
    allowed site passed."""
    res = _explained([_finding("maglev_k_nested")] * 3, {KEY: {"maglev.c:maglev_k_nested": 2}})
    assert not res.passed and len(res.unexplained) == 3 and res.pin_errors


def test_a_violation_at_a_new_site_fails():
    """Kills: any new site of an allowed rule passed."""
    res = _explained([_finding("maglev_k_nested"), _finding("maglev_k_sliding")],
                     {KEY: {"maglev.c:maglev_k_nested": 1}})
    assert [f.function for f in res.unexplained] == ["maglev_k_sliding"]
    assert not res.passed


def test_a_pin_without_findings_fails():
    """A pin that no longer matches anything must be lowered (the list stays tight)."""
    res = _explained([], {KEY: {"maglev.c:maglev_k_nested": 1}})
    assert not res.passed and res.pin_errors


def test_site_is_the_enclosing_function_not_the_line():
    """Line numbers churn; the site is the C function that encloses the line."""
    src = ["static int maglev_k_nested(const double *x, double *out)", "{", "  double w0;",
           "  w0 = x[0];", "}", "", "#define MAGLEV_NX 3", "int maglev_nested(const double *x)",
           "{", "  return 0;", "}"]
    assert site_of(src, 4) == "maglev_k_nested"
    assert site_of(src, 7) == "#define MAGLEV_NX"
    assert site_of(src, 10) == "maglev_nested"
    assert site_of(src, 6) == "file scope"


def _functions(text: str) -> dict[str, str]:
    """C function name -> body, of a generated file."""
    out = {}
    for m in re.finditer(r"^static (?:int|void) (\w+)\(.*?\n\{\n(.*?)\n\}\n", text, re.M | re.S):
        out[m.group(1)] = m.group(2)
    return out


def test_identifier_length_reasons_are_true_of_the_generated_kernels():
    """The reasons say: w's are single-assignment in the kernels with checks, reused
    registers in the reference kernels. Kills the old reason ("single-assignment
    temporaries" everywhere, false for live-variable kernels), and a generator change that
    makes either statement false."""
    fns = _functions((GEN / "maglev.c").read_text())
    guarded = {n: b for n, b in fns.items() if n.startswith("maglev_k_") and "status" in b}
    plain = {n: b for n, b in fns.items() if n.startswith("maglev_k_ref_")}
    assert guarded and plain
    for name, body in guarded.items():
        writes = re.findall(r"^\s*(w\d+) = ", body, re.M)
        assert len(writes) == len(set(writes)), f"{name} assigns a w twice"
    for name, body in plain.items():
        writes = re.findall(r"^\s*(w\d+) = ", body, re.M)
        assert len(writes) > len(set(writes)), f"{name}: no w reused"
    allow = ALLOWED[KEY]
    assert any("assigned once" in a.reason for a in allow)
    assert any("reused" in a.reason for a in allow)


def test_magic_number_reason_of_the_validators_is_the_tolerance():
    """The validators' constant is 2 (1 - 1e-12) in double, 2 (1 - 1e-6) in float (the
    declared tolerance), not a 'coefficient'."""
    d = _functions((GEN / "maglev.c").read_text())["maglev_valid_nested"]
    f = _functions((GEN / "maglev_f32.c").read_text())["maglevf_valid_nested"]
    assert "1.999999999998" in d and "1.999998f" in f
    (a,) = [a for a in ALLOWED[("clang-tidy", "readability-magic-numbers")]
            if a.sites.endswith("valid_nested")]
    assert "1.999999999998 " in a.reason and "1.999998f" in a.reason
    assert a.reason.startswith("not a coefficient")


def _fake_output(calls, mutate=None):
    parsed = {"E": {}}
    for v in ("f", "d"):
        for i, c in enumerate(calls):
            parsed["E"][(v, i)] = (int(Status[c.status]), 1)
    if mutate:
        mutate(parsed)
    return parsed


def test_pil_error_paths_cover_every_rejection_kind():
    """The target runs NaN/inf, invalid parameters, bad limits, singular gap, zero current
    and negative radicand: statuses 1..5 (and +inf limits: 0)."""
    st = {int(Status[c.status]) for c in cases.adversarial_calls()}
    assert st == {0, 1, 2, 3, 4, 5}


def test_pil_judge_flags_a_wrong_status_and_a_written_output():
    """Kills a PIL that runs only status-0 inputs or ignores the error-path lines: the
    judge counts a wrong status, an output written on error and a missing line."""
    calls = cases.adversarial_calls()
    ok = pil_errors.judge(_fake_output(calls))
    assert all(e["wrong_status"] == 0 and e["written"] == 0 and e["missing"] == 0
               for e in ok.values())
    i = next(k for k, c in enumerate(calls) if c.status == "ERR_DOMAIN")

    def break_it(p):
        p["E"][("f", i)] = (0, 1)  # negative radicand accepted
        p["E"][("d", 0)] = (int(Status[calls[0].status]), 0)  # output written
        del p["E"][("d", 1)]

    bad = pil_errors.judge(_fake_output(calls, break_it))
    assert bad["f"]["wrong_status"] == 1
    assert bad["d"]["written"] == (calls[0].status != "OK") and bad["d"]["missing"] == 1
