"""The static analysis of the generated C (``maglev_sym.embedded.static_analysis``): every
finding is accepted by an argued entry of the deviation table (by rule and generator
construct), no entry is stale, and a new controller needs no new entry.

As strict as ``make static-analysis`` (a finding that maps to a requested generator change
fails too), so CI runs the analysis once, here.  Skipped, with the reason, when cppcheck,
clang-tidy or gcc is missing.  The table's logic is tested without analysers in
tests/test_embedded_contract.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from maglev_sym.embedded.toolchain import have

REPO = Path(__file__).resolve().parents[1]

need_static = pytest.mark.skipif(
    not (have("cppcheck") and (have("clang-tidy") or have("clang-tidy-14")) and have("gcc")),
    reason="cppcheck / clang-tidy / gcc not installed (apt-get install -y cppcheck clang-tidy)")


def _check(res):
    assert not res.unexplained, res.unexplained[:10]
    assert not res.skipped, res.skipped  # every analyser ran
    assert not res.stale, [d.construct for d in res.stale]  # every entry accepts something
    assert not res.placeholders, res.placeholders  # every entry is argued
    assert res.passed
    assert not any(f.tool == "gcc -fanalyzer" for f in res.findings)
    assert not any(f.rule.startswith("clang-analyzer") for f in res.findings)


@need_static
def test_static_analysis_findings_are_all_accepted(tmp_path):
    """Kills: a generator change that adds a finding of a new rule or construct (or of a
    rule the generator must not emit, the table's generator_changes), one that removes a
    construct (its entry goes stale), and an unargued entry."""
    from maglev_sym.embedded.report_checks import GENERATOR_CHANGE_TEXT
    from maglev_sym.embedded.static_analysis import run_static_analysis

    res = run_static_analysis(base=tmp_path)
    assert set(res.table.generator_changes.values()) <= set(GENERATOR_CHANGE_TEXT)
    _check(res)
    # the compliance matrix in docs is this run's (issue 25 item 5: checked for staleness)
    from maglev_sym.embedded.misra_matrix import render

    assert (REPO / "docs" / "MISRA.md").read_text() == render(res), (
        "docs/MISRA.md is stale: run make static-analysis")


@need_static
@pytest.mark.slow
def test_a_new_controller_needs_no_new_deviation(tmp_path):
    """The one-file controller, for the static analysis: the package with the sliding-mode
    module copied under a new name generates the API with the copy's functions (kernels,
    wrappers, batch forms, stage, limited variant, validator, header macros), whose
    findings the table accepts with no entry added and none stale.  The analysers with
    entries in the table run (cppcheck, clang-tidy, clang -Weverything); gcc -fanalyzer,
    which has none and reports nothing on the real tree (the test above), does not."""
    from maglev_sym.embedded.static_analysis import ANALYSERS, run_static_analysis

    pkg = tmp_path / "pkg"
    shutil.copytree(REPO / "maglev_sym", pkg / "maglev_sym",
                    ignore=shutil.ignore_patterns("__pycache__", "_data"))
    ctrl = pkg / "maglev_sym" / "controllers"
    text = (ctrl / "sliding.py").read_text()
    assert text.count('name="sliding"') == 1
    (ctrl / "sliding_copy.py").write_text(text.replace('name="sliding"', 'name="sliding_copy"'))
    gen = tmp_path / "generated"
    env = dict(os.environ, PYTHONPATH=str(pkg), MAGLEV_SYM_BUILD_DIR=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "maglev_sym", "codegen", "--out", str(gen)],
                          cwd=pkg, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "maglev_sliding_copy_batch(" in (gen / "maglev.h").read_text()
    res = run_static_analysis(source_dir=gen, base=tmp_path,
                              analysers=[a for a in ANALYSERS if a != "gcc -fanalyzer"])
    assert any("sliding_copy" in f.function for f in res.findings)
    _check(res)
