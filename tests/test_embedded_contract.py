"""The embedded checks check what they claim (issue 15, item 5; issue 23, item 2): the
static-analysis deviations are accepted by rule and generator construct with true reasons,
stale or unargued entries fail, and the PIL run judges the error paths it runs on the
target.  No analyser or QEMU is needed: the logic is fed synthetic findings / firmware
output, and the reasons are checked on generated/.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

from maglev_sym.embedded import cases, pil_errors
from maglev_sym.embedded.static_analysis import AnalysisResult, Finding, explain, site_of
from maglev_sym.embedded.static_deviations import (
    PLACEHOLDER,
    TABLE,
    Deviation,
    load_table,
    propose,
    updated_table,
    vocabulary,
    write_table,
)
from maglev_sym.spec.status import Status
from maglev_sym.spec.vectors import REL_TOL_VALUE

GEN = Path(__file__).resolve().parents[1] / "generated"
KEY = ("clang-tidy", "readability-identifier-length")


def _finding(function: str, file: str = "maglev.c", message: str = "variable name 'w1' is too "
             "short, expected at least 3 characters", key=KEY, text: str = "  w1 = 2.0;"
             ) -> Finding:
    return Finding(key[0], key[1], file, 10, message, text, function)


def _explained(findings, table=None):
    return explain(AnalysisResult(findings=findings), table)


def _used_only(findings):
    """The package's table cut to the entries these findings use (no stale entry)."""
    table = load_table()
    res = _explained(findings, table)
    used = {id(f.deviation) for f in res.findings}
    return replace(table, deviations=tuple(d for d in table.deviations if id(d) in used))


def test_an_instance_of_an_argued_construct_is_accepted():
    """Control: a kernel's work variable is accepted by its construct's entry."""
    fs = [_finding("maglev_k_nested"), _finding("maglevf_k_sliding", "maglev_f32.c")]
    res = _explained(fs, _used_only(fs))
    assert res.passed and not res.unexplained
    assert {f.deviation.construct for f in res.findings} == {
        "the work variables w0..wN of the kernels with domain checks (<p>k_<function>; the "
        "firmware's <p>fw_law_<controller> and <p>fw_rhs)"}


#: the name of a function no plant's manifest has (a controller not yet written): a
#: registered name would be covered already (the one-file probes add controllers)
NEW = "unwritten_controller"


def test_the_new_name_is_in_no_manifest():
    from maglev_sym.embedded import api

    assert NEW not in set(api.function_names()) | set(api.controller_kinds())


def test_a_new_function_of_a_known_construct_needs_no_entry():
    """The patterns name families, expanded from the manifest: the kernel of a function
    the manifest gains (a new controller) is accepted by the same entry.  Kills patterns
    that list today's functions (the per-site pins they replace)."""
    table = load_table()
    f = _finding(f"maglev_k_{NEW}")
    vocab = vocabulary()
    assert not any(d.covers(f, vocab) for d in table.deviations)  # not in this manifest
    vocab["fn"] = vocab["fn"][:-1] + f"|{NEW})"
    assert any(d.covers(f, vocab) and d.argued for d in table.deviations)


def test_patterns_name_no_function_or_gain_vector_of_the_manifest():
    """No entry's pattern types a manifest function, controller or reference: every family
    is a placeholder, so a new controller needs zero new entries."""
    from maglev_sym.embedded import api

    names = set(api.function_names()) | set(api.controller_kinds()) | set(api.reference_kinds())
    for d in load_table().deviations:
        for pat in filter(None, (d.site, d.line, d.message)):
            words = set(re.findall(r"[A-Za-z_]\w*", re.sub(r"\{\w+\}", " ", pat)))
            assert not words & names, (d.construct, words & names)


def test_a_finding_outside_every_construct_fails():
    """Kills an allow-list keyed by rule only: a short name that is not a work variable or
    a documented argument, a magic number on a line of no accepted shape, an unused static
    helper."""
    fs = [_finding("maglev_k_nested", message="variable name 'q' is too short"),
          _finding("maglev_k_nested", key=("clang-tidy", "readability-magic-numbers"),
                   message="7 is a magic number", text="  if (w3 > 7) {"),
          _finding("maglev_all_positive", key=("cppcheck", "unusedFunction"),
                   message="The function 'maglev_all_positive' is never used.")]
    res = _explained(fs)
    assert len(res.unexplained) == 3 and not res.passed


def test_a_stale_entry_fails():
    """An entry that accepts nothing fails the run (the table stays tight)."""
    fs = [_finding("maglev_k_nested")]
    table = _used_only(fs)
    extra = Deviation(KEY[0], KEY[1], "a construct that is gone", r"{stem}\.c:{p}gone",
                      "x" * 50)
    res = _explained(fs, replace(table, deviations=table.deviations + (extra,)))
    assert res.stale == [extra] and not res.unexplained and not res.passed


def test_generator_changes_are_never_accepted_nor_proposed():
    """A rule that names a generator change (G1: `double w0, w1;`) is a defect to fix."""
    table = load_table()
    key = next(k for k, v in table.generator_changes.items() if v == "G1")
    f = _finding("maglev_k_nested", key=key, message="comma operator")
    res = _explained([f], table)
    assert res.unexplained == [f] and f.deviation is None
    assert propose([f], table) == []


def test_update_adds_placeholders_drops_stale_keeps_arguments(tmp_path):
    """The update command's table: argued entries kept verbatim and in order, stale ones
    dropped, one TODO entry per new construct (never an argument), which the check then
    rejects until a human writes the reason."""
    fs = [_finding("maglev_k_nested"),
          _finding(f"maglev_{NEW}_batch", key=("cppcheck", "misra-c2012-17.8"),
                   message="MISRA 17.8"),
          _finding(f"maglevf_{NEW}_batch", "maglev_f32.c", key=("cppcheck", "misra-c2012-17.8"),
                   message="MISRA 17.8")]
    table = load_table()
    new, dropped, added = updated_table(fs, table)
    kept = [d for d in new.deviations if d.argued]
    assert len(kept) == 1 and kept[0] in table.deviations
    assert len(dropped) == len(table.deviations) - 1
    (a,) = added  # one construct: both files, both prefixes
    assert a.reason.startswith(PLACEHOLDER) and a.construct.startswith(PLACEHOLDER)
    assert a.site == r"{stem}(?:_f32)?\.c:{p}" + NEW + "_batch"
    res = _explained(fs, new)
    assert not res.passed and res.placeholders == [a] and len(res.unexplained) == 2
    write_table(new, tmp_path / "t.json")
    assert load_table(tmp_path / "t.json").deviations == new.deviations


def test_the_table_file_is_written_in_its_stable_layout(tmp_path):
    """The committed table is byte-identical to what the update command writes for it."""
    write_table(load_table(), tmp_path / "t.json")
    assert (tmp_path / "t.json").read_bytes() == TABLE.read_bytes()


def test_site_is_the_enclosing_function_not_the_line():
    """Line numbers churn; the site is the C function that encloses the line (a size_t
    function too: the firmware API's ctx_size; kills a site_of that names it 'file scope',
    which no deviation's site can then tell from any other file-scope finding)."""
    src = ["static int maglev_k_nested(const double *x, double *out)", "{", "  double w0;",
           "  w0 = x[0];", "}", "", "#define MAGLEV_NX 3", "int maglev_nested(const double *x)",
           "{", "  return 0;", "}", "size_t maglev_nested_ctx_size(void)", "{",
           "  return sizeof(maglev_nested_ctx_t);", "}"]
    assert site_of(src, 4) == "maglev_k_nested"
    assert site_of(src, 7) == "#define MAGLEV_NX"
    assert site_of(src, 10) == "maglev_nested"
    assert site_of(src, 6) == "file scope"
    assert site_of(src, 12) == site_of(src, 14) == "maglev_nested_ctx_size"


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
    reasons = [d.reason for d in load_table().deviations if (d.tool, d.rule) == KEY]
    assert any("assigned once" in r for r in reasons)
    assert any("reused" in r for r in reasons)


def test_magic_number_reason_of_the_validators_is_the_tolerance():
    """The validators' constant of alpha*K >= 2*beta is 2 (1 - rel_tol) with the declared
    tolerance of the precision, not a 'coefficient'; the relation entry's line shape
    matches exactly those lines of the validators."""
    d = _functions((GEN / "maglev.c").read_text())["maglev_valid_nested"]
    f = _functions((GEN / "maglev_f32.c").read_text())["maglevf_valid_nested"]
    assert repr(2 * (1 - REL_TOL_VALUE["double"])) in d
    assert f"{2 * (1 - REL_TOL_VALUE['float']):.7g}f" in f
    (rel,) = [e for e in load_table().deviations if e.rule == "readability-magic-numbers"
              and e.construct.startswith("the constant of a relation")]
    assert rel.reason.startswith("not a coefficient") and "REL_TOL_VALUE" in rel.reason
    for body in (d, f):
        hits = [ln for ln in body.splitlines() if re.search(rel.line, ln)]
        assert len(hits) == 1 and re.search(r"\d\.\d+f? \* v\[2\]", hits[0])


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
