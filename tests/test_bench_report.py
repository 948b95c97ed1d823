"""docs/BENCHMARKS.md is written by ``make bench`` (benchmarks/run.py measures,
benchmarks/report.py writes), with the speed summary at its top (the README no longer
carries one), the counts against the budget and the generated simulator's size, compile
time and trajectories against the baseline commit's.

Mutants killed: a table row of one model with another's numbers, a count over the budget
reported as within it, a report without its summary or without the simulator's section,
a renamed check helper (its comment lost from the report).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

import bench_cases  # noqa: E402
import report  # noqa: E402
import run  # noqa: E402


def _ctx():
    cg = {}
    for k, impl in enumerate(("gen", "hw", "lean")):
        for j, model in enumerate(bench_cases.MODELS[impl]):
            for i, (c, r) in enumerate(bench_cases.CASES):
                if impl == "gen" or r == "sine":
                    cg[impl, c, r, model] = 1000 + 100 * k + 10 * j + i
    bt = {("this commit", 1): 3000.0, ("this commit", 2): 5700.0,
          ("this commit", 1, "best"): 3100.0, ("this commit", 2, "best"): 6000.0}
    budget = {"steps": 10000, "tolerance": 0.02,
              "per_step": {"nested/sine": 1000, "sliding/sine": 950,
                           "nested/sine/mismatch_l": 1020}}
    sim = {"baseline": "1f17668", "reps": 3, "load": ("1.0 1.0 1.0", "1.2 1.1 1.0"),
           "flags": "-std=c99 -O2 -fPIC -c", "cc": "gcc 12",
           "sizes": {"this tree": {"maglev_sim.c": (157000, 7000), "ball_sim.c": (107000, 5000)},
                     "1f17668": {"maglev_sim.c": (424000, 16148), "ball_sim.c": (287000, 11000)}},
           "compile": {"this tree": (3.1, 3.3, [3.1, 3.3, 3.4]),
                       "1f17668": (7.0, 7.5, [7.0, 7.5, 8.0])},
           "compare": "420 runs: 420 identical bit for bit"}
    return {"cg": cg, "cg_libm": {k: 400 + v % 10 for k, v in cg.items()}, "batch": bt,
            "batch_reps": 9, "batch_n": 4000, "fixed": (28e-6, 24e-6, 15e-6, 12e-6),
            "scaling_reps": 21, "scaling_n": 1000,
            "scaling": {"batch": (0.93, 0.7, 1.1, 2500.0, 4650.0),
                        "spin": (0.95, 0.6, 1.2, 500.0, 950.0)},
            "wall": {"nested": (1.0, 2.0, 1.1), "sliding": (1.0, 2.0, 1.2)}, "wall_steps": 10000,
            "load": "0.1 0.2 0.3", "load_end": "0.2 0.2 0.3", "machine": {"cpu": "test"},
            "codegen": (9.1, 13.9, 9.6), "codegen_reps": 3, "cg_steps": 10000,
            "sincos_share": {(c, r, m): 0.5 for c, r in bench_cases.CASES
                             for m in ("nominal", "mismatch")},
            "budget": budget, "sim": sim, "compare": "(the issue 13 comparison)"}


def test_the_summary_rows_carry_their_own_models_numbers():
    text = report.summary(_ctx())
    # gen nominal 1000.., m off 1010.., L off 1020..; lean (k = 2) 1200..
    assert "| generated simulator, now (nominal) | 1,000 | 1,001 | 1,002 | 1,003 |" in text
    assert "| generated simulator, now (m 10 % off) | 1,010 | 1,011 | 1,012 | 1,013 |" in text
    assert "| lean hand-written loop (`hw_simulate_lean`), nominal | 1,200 | 1,201 |  |  |" in text
    assert "2-thread efficiency 93% (the median of 21 back-to-back pairs; a pure-arithmetic " \
        "loop: 95%" in text
    # the simulator's size and compile time, this tree's (157 kB, 3.1 s) and the baseline's
    assert "`generated/maglev_sim.c`: 157.0 kB, its -O2 compile 3.1 s user CPU (the best of " \
        "3); 1f17668: 424.0 kB, 7.0 s in the same run" in text


def test_the_report_has_the_summary_the_budget_and_the_simulator_sections(tmp_path):
    ctx = _ctx()
    text = report.write_report(tmp_path / "BENCHMARKS.md", ctx)
    assert (tmp_path / "BENCHMARKS.md").read_text() == text
    assert text.index("## Summary") < text.index("## Instructions per RK4 step")
    assert report.summary(ctx) in text
    # nested/sine 1000 vs 1000: within; sliding/sine 1001 vs 950 (+5.4 %): over;
    # nested/sine/mismatch_l 1020 vs 1020
    assert "| nested/sine | 1,000.0 | 1,000 | +0.00% | within |" in text
    assert "| sliding/sine | 1,001.0 | 950 | +5.37% | OVER |" in text
    assert "| nested/sine/mismatch_l | 1,020.0 | 1,020 | +0.00% | within |" in text
    assert "| `generated/maglev_sim.c` | 157.0 kB, 7,000 lines | 424.0 kB, 16,148 lines |" in text
    assert "| best | 3.10 s | 7.00 s |" in text
    assert "420 runs: 420 identical bit for bit" in text
    assert "\n\n\n" not in text and text.endswith("\n")


def test_the_budget_in_the_repository_is_the_tests():
    """The report's budget table reads benchmarks/budget.json, whose tolerance the perf
    test applies: +2 %."""
    budget = json.loads((REPO / "benchmarks" / "budget.json").read_text())
    assert budget["tolerance"] == 0.02
    assert len(budget["per_step"]) == 12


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
    lines = report.check_comments(REPO / "generated" / "maglev_sim.c")
    assert [ln.split("`")[1] for ln in lines] == [f"maglev_sim_{n}" for n in report.CHECK_HELPERS]
    assert "tested before the divisions by k" in lines[0]
    assert "passes" in lines[2]


def test_check_comments_refuses_a_file_without_them(tmp_path):
    p = tmp_path / "sim.c"
    p.write_text("static inline int maglev_sim_check(const double *o, int ks)\n{\n}\n")
    with pytest.raises(ValueError, match="no comment"):
        report.check_comments(p)


def test_the_simulator_sources_of_a_commit_are_read_without_a_checkout(tmp_path):
    """simsize.generated_at reads the baseline's generated/ with git archive."""
    import simsize

    g = simsize.generated_at(REPO, "HEAD", tmp_path)
    if g is None:
        pytest.skip("not a git checkout")
    assert simsize.source_stats(g / "maglev_sim.h")[0] > 0
    assert simsize.generated_at(REPO, "no-such-commit", tmp_path / "x") is None
