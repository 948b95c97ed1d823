"""The README's speed summary is written by ``make bench`` (benchmarks/run.py), between
two markers, not copied by hand.

Mutants killed: the markers removed from the README (the next ``make bench`` would fail
late, after its measurements), a summary written outside them (the prose around lost),
a table row of one model with another's numbers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

import run  # noqa: E402


def _ctx():
    cg = {}
    for k, impl in enumerate(("gen", "lean")):
        for j, model in enumerate(run.MODELS[impl]):
            for i, (c, r) in enumerate(run.CASES):
                if impl == "gen" or r == "sine":
                    cg[impl, c, r, model] = 1000 + 100 * k + 10 * j + i
    bt = {("this commit", 1): 3000.0, ("this commit", 2): 5700.0,
          ("this commit", 1, "best"): 3100.0, ("this commit", 2, "best"): 6000.0}
    return {"cg": cg, "cg_libm": {k: 400 + v % 10 for k, v in cg.items()}, "batch": bt,
            "batch_reps": 9, "fixed": (28e-6, 24e-6, 15e-6, 12e-6), "scaling_reps": 21,
            "scaling": {"batch": (0.93, 0.7, 1.1, 2500.0, 4650.0),
                        "spin": (0.95, 0.6, 1.2, 500.0, 950.0)},
            "wall": {"nested": (1.0, 2.0, 1.1), "sliding": (1.0, 2.0, 1.2)},
            "load": "0.1 0.2 0.3", "codegen": (9.1, 13.9, 9.6), "codegen_reps": 3}


def test_the_readme_has_the_markers_of_the_speed_summary():
    text = (REPO / "README.md").read_text()
    a, b = text.find(run.README_START), text.find(run.README_END)
    assert 0 <= a < b, "README.md: the make-bench markers are missing"
    assert "| generated simulator, now (nominal) |" in text[a:b]


def test_update_readme_replaces_only_the_text_between_the_markers(tmp_path):
    p = tmp_path / "README.md"
    p.write_text(f"head\n{run.README_START}\nold numbers\n{run.README_END}\ntail\n")
    summary = run.readme_summary(_ctx())
    run.update_readme(p, summary)
    text = p.read_text()
    assert text.startswith("head\n") and text.endswith("tail\n")
    assert "old numbers" not in text and summary in text
    # the rows carry their own model's counts: gen nominal 1000.., m off 1010.., L off 1020..
    assert "| generated simulator, now (nominal) | 1,000 | 1,001 | 1,002 | 1,003 |" in text
    assert "| generated simulator, now (m 10 % off) | 1,010 | 1,011 | 1,012 | 1,013 |" in text
    assert "| lean hand-written loop (`hw_simulate_lean`), nominal | 1,100 | 1,101 |  |  |" in text
    assert "2-thread efficiency 93% (the median of 21 back-to-back pairs; a pure-arithmetic " \
        "loop: 95%" in text


def test_update_readme_refuses_a_readme_without_the_markers(tmp_path):
    p = tmp_path / "README.md"
    p.write_text("no markers\n")
    with pytest.raises(ValueError, match="markers"):
        run.update_readme(p, "x")
    assert p.read_text() == "no markers\n"


def test_the_scaling_driver_builds_and_reports_both_workloads(tmp_path):
    """benchmarks/scaling.c (make bench's 2-thread measurement) compiles with the
    library's flags, its batch's runs complete (it exits 1 otherwise: run.scaling raises)
    and it prints its two lines with ordered statistics."""
    res = run.scaling(tmp_path, 4, 1)
    assert set(res) == {"batch", "spin"}
    for name, (med, lo, hi, r1, r2) in res.items():
        assert 0 < lo <= med <= hi, name
        assert r1 > 0 and r2 > 0, name


def test_the_report_quotes_the_comment_of_every_check_helper_of_the_generated_loop():
    """make bench's "what the loop checks" section is read from generated/maglev_sim.c:
    one line per helper, its words the comment's (a renamed helper or a lost comment
    fails here, not in the next make bench)."""
    lines = run.check_comments(REPO / "generated" / "maglev_sim.c")
    assert [ln.split("`")[1] for ln in lines] == [f"maglev_sim_{n}" for n in run.CHECK_HELPERS]
    assert "tested before the divisions by k" in lines[0]
    assert "passes" in lines[2]


def test_check_comments_refuses_a_file_without_them(tmp_path):
    p = tmp_path / "sim.c"
    p.write_text("static inline int maglev_sim_check(const double *o, int ks)\n{\n}\n")
    with pytest.raises(ValueError, match="no comment"):
        run.check_comments(p)
