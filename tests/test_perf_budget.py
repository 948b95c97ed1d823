"""Instruction budget of the generated simulator (callgrind counts, not wall time).

``benchmarks/cg_driver.c`` runs one closed loop of the generated ``maglev_simulate``
(controller at every RK4 stage, logs on) under ``valgrind --tool=callgrind``; the cost
of a step is ``(Ir(N steps) - Ir(0 steps)) / N``, so start-up and set-up cancel and the
count is the same on every run of the same binary: machine noise cannot fail (or pass)
this test.  It fails when a count exceeds ``benchmarks/budget.json`` by more than the
budget's tolerance (a regression such as re-validating the parameters at every stage
costs thousands of instructions per step).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
GENERATED = REPO / "generated"
BUDGET = json.loads((BENCH / "budget.json").read_text())

pytestmark = pytest.mark.skipif(shutil.which("valgrind") is None,
                                reason="valgrind is not installed: instruction counts need "
                                       "valgrind --tool=callgrind (apt-get install valgrind)")


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cg") / "cg_driver"
    flags = [f for f in STRICT_FLAGS if f != "-Werror"]  # the library's flags
    cmd = [find_compiler(), *flags, f"-I{GENERATED}", f"-I{BENCH}", str(BENCH / "cg_driver.c"),
           str(BENCH / "handwritten.c"), str(GENERATED / "maglev.c"),
           str(GENERATED / "maglev_sim.c"), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def instructions(driver: Path, *args: str) -> int:
    """Total Ir of one run of the driver under callgrind."""
    proc = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
                           str(driver), *args], capture_output=True, text=True)
    m = re.search(r"Collected : (\d+)", proc.stderr)
    assert m, proc.stderr[-2000:]
    assert proc.returncode == 0, f"the run did not complete (status {proc.returncode})"
    return int(m.group(1))


def per_step(driver: Path, impl: str, controller: str, reference: str, n: int,
             model: str = "nominal") -> float:
    return (instructions(driver, impl, controller, reference, str(n), model)
            - instructions(driver, impl, controller, reference, "0", model)) / n


@pytest.mark.parametrize("case", sorted(BUDGET["per_step"]))
def test_instructions_per_rk4_step_within_budget(driver, case):
    controller, reference, *model = case.split("/")  # model: nominal (default) or mismatch
    got = per_step(driver, "gen", controller, reference, BUDGET["steps"], *model)
    budget = BUDGET["per_step"][case]
    assert got <= budget * (1 + BUDGET["tolerance"]), (
        f"{case}: {got:.0f} instructions per RK4 step, budget {budget} "
        f"(+{BUDGET['tolerance']:.0%}); see docs/BENCHMARKS.md")


def test_the_budget_check_fails_on_a_slower_loop(driver):
    """The same measurement of a slower loop (benchmarks/handwritten.c, which evaluates
    the reference at every stage) is over the budget."""
    hw = per_step(driver, "hw", "nested", "sine", 1000)
    assert hw > BUDGET["per_step"]["nested/sine"] * (1 + BUDGET["tolerance"])


@pytest.mark.parametrize("controller", ["nested", "sliding"])
def test_a_model_with_the_exact_inductance_runs_the_exact_l_kernel(driver, controller):
    """m 10 % off with L exact runs the exact_l loop (no mismatch term, no gap_l), L off
    by 1e-9 the general one: the trajectories agree to ~1e-9, so the difference of the
    counts is the general kernel's extra work (about 40 instructions per step; libm's
    share cancels).  Mutant killed: the dispatch never choosing exact_l (the counts equal),
    or choosing it with L mismatched (also equal)."""
    exact = per_step(driver, "gen", controller, "sine", 2000, "mismatch")
    general = per_step(driver, "gen", controller, "sine", 2000, "mismatch_l")
    assert general - exact > 20, (exact, general)
