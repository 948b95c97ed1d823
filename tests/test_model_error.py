"""The bias cap of nested_integral, the +-5 % set's run count, and the docs that print them
(docs/NESTED_INTEGRAL.md's measured block, docs/REPRODUCTION.md's readings note)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from maglev_sym.analysis import compare
from maglev_sym.analysis.model_error import bias_cap, jerk_cap, model_error_set, n_runs
from maglev_sym.controllers import default_gains
from maglev_sym.controllers import nested_integral as ni
from maglev_sym.plants import plants
from maglev_sym.reports import nested_integral as report
from maglev_sym.studies.readings import READINGS, ReadingResult, unit_note

ROOT = Path(__file__).resolve().parents[1]
E = sp.symbols("e1 e2 e3", real=True)


def _v_of_z(gains, e1, e2, e3):
    """v(z) of the declared law at the errors e, as a numpy function of z."""
    v = ni.virtual_input(ni.coordinates(ni.Z, sp.Matrix(E)))
    sub = dict(zip(ni.GAINS.symbols, [getattr(gains, f) for f in ni.GAINS.names]))
    sub.update(dict(zip(E, (e1, e2, e3))))
    return sp.lambdify(ni.Z, v.subs(sub), "numpy")


def _holds(f, gains) -> bool:
    """Some z gives v(z) = 0 (a sign change of v over z, saturations included)."""
    z = np.linspace(-20, 20, 40001) * gains.gamma / gains.omega
    v = np.array([float(f(x)) for x in z])
    return bool(v.min() <= 0 <= v.max())


@pytest.mark.parametrize("plant", list(plants()))
def test_bias_cap_is_the_largest_acceleration_bias_the_declared_law_holds(plant):
    """At rest with e3 = -b the declared v(z) has a zero iff b <= gamma omega^2 / 3.
    Kills: a cap of gamma omega^2 / 2 or gamma omega^3 / 3, a T4 or a level changed in
    the declaration without the cap."""
    g = default_gains("nested_integral", plants()[plant])
    cap = bias_cap(g)
    for sign in (1, -1):
        assert _holds(_v_of_z(g, 0, 0, -sign * 0.999 * cap), g)
        assert not _holds(_v_of_z(g, 0, 0, -sign * 1.001 * cap), g)


@pytest.mark.parametrize("plant", list(plants()))
def test_jerk_cap_is_the_largest_jerk_bias_the_declared_law_holds(plant):
    """e = 0 and e3' = v + d: v(z) = -d has a solution iff abs(d) <= gamma omega^3.
    Kills: a jerk cap off by a factor omega or 3."""
    g = default_gains("nested_integral", plants()[plant])
    f = _v_of_z(g, 0, 0, 0)
    d = jerk_cap(g)
    for k, ok in ((0.999, True), (1.001, False)):
        assert _holds(lambda z, k=k: f(z) + k * d, g) is ok
        assert _holds(lambda z, k=k: f(z) - k * d, g) is ok


def test_n_runs_counts_the_runs_of_the_set():
    """Kills: a run count that forgets the exact-model runs or a sample period."""
    s = model_error_set(compare.Row("nested_integral", "nested_integral"), n_random=2)
    assert s.n_runs == n_runs(2) == len(compare.SAMPLE_PERIODS) * (1 + len(compare.PERTURBATIONS) + 2)
    assert s.n_errors == s.n_runs - len(compare.SAMPLE_PERIODS)


def _block(text: str) -> str:
    i, j = text.index(report.BEGIN), text.index(report.END)
    return text[i + len(report.BEGIN):j].strip()


def test_nested_integral_doc_holds_what_the_code_writes():
    """docs/NESTED_INTEGRAL.md's measured block is what ``python -m
    maglev_sym.reports.nested_integral`` writes now (run count, caps, the +-5 % table).
    Kills: a stale doc (the old "1,040 runs", old medians), a changed default gain or
    N_RANDOM without the doc regenerated."""
    doc = (ROOT / "docs" / "NESTED_INTEGRAL.md").read_text(encoding="utf-8")
    block = _block(doc)
    assert f"{n_runs():,} runs" in block
    for name, p in plants().items():
        assert f"{bias_cap(default_gains('nested_integral', p)):.3g} " in block, name
    assert block == report.measured_markdown().strip()


def test_update_refuses_a_doc_without_markers(tmp_path):
    """Kills: an update that appends the block (or overwrites the proof) without markers."""
    doc = tmp_path / "doc.md"
    doc.write_text("# proof only\n", encoding="utf-8")
    with pytest.raises(ValueError, match="no block"):
        report.update(doc)
    assert doc.read_text(encoding="utf-8") == "# proof only\n"


class _Run:
    completed, status, t_stop = True, "completed", 16.0
    metrics = {"final_error": 0.0}


def test_unit_note_says_which_readings_contradict_the_unit():
    """Every reading with 0.5 = F3(0) is said to contradict the printed unit (A), every
    reading that keeps 0.5 A is not, and the one nearest its equilibrium current is named.
    Kills: the note keyed by a label instead of the reading's x3_mode, a wrong nearest."""
    results = []
    for r in READINGS:
        res = ReadingResult(r, r.x0(-0.1) if r.x3_mode == "current" else (-0.1, 0.0, 0.48))
        res.verdicts = {"Fig. 2-4": (True, ""), "Fig. 8": (False, "")}
        res.fig8 = {0.1: _Run(), 0.0: None}
        results.append(res)
    note = unit_note(results)
    for r in READINGS:
        line = next(ln for ln in note.splitlines() if ln.startswith(f"* {r.label}:"))
        assert ("contradicts the printed unit (A)" in line) is (r.x3_mode == "flat")
    nearest = min((r for r in READINGS if r.x3_mode == "current"),
                  key=lambda r: abs(0.5 - (1.4563 / np.sqrt(r.params().Ce / READINGS[0].params().Ce))))
    assert f"the unit, {nearest.label} puts 0.5 A closest" in note
