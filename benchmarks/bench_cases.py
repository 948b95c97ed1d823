"""What ``make bench`` measures, shared by the measurements (run.py) and the report
(report.py): the runs, the models, the paths."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from maglev_sym.codegen.simulator.refs import HARMONIC_ANCHOR as ANCHOR  # noqa: E402

GEN = ROOT / "generated"
X0 = (0.4, 0.0, 6.5)
DT = 1e-3
#: issue 12's batch target and the baseline's rate on the machine where it was set
#: ("Batch, 4,000 runs of 1 s: 2,846 sims/s on one thread"; target 7,000 per thread)
ISSUE_TARGET_RATE, ISSUE_BASELINE_RATE = 7000, 2846
CASES = [("nested", "sine"), ("sliding", "sine"), ("nested", "bezier"), ("sliding", "bezier")]
#: the controller models of benchmarks/cg_driver.c measured per loop (mismatch_l: the
#: generated loop's general kernels; the hand-written loops have one kernel)
MODELS = {"gen": ("nominal", "mismatch", "mismatch_l"), "hw": ("nominal", "mismatch"),
          "lean": ("nominal", "mismatch")}
MODEL_LABELS = {"nominal": "nominal", "mismatch": "m 10 % off",
                "mismatch_l": "m 10 % off, L 1e-9 off"}
#: glibc's sincos takes its short path for |x| < 0.855469 (0x3feb6000, s_sin.c)
GLIBC_SINCOS_SHORT = 0.855469
#: the commit before issue 23's one-loop-per-shape simulator: its size, compile time and
#: trajectories are measured against this tree's
SIM_BASELINE = "1f17668"

__all__ = ["HERE", "ROOT", "GEN", "ANCHOR", "X0", "DT", "ISSUE_TARGET_RATE",
           "ISSUE_BASELINE_RATE", "CASES", "MODELS", "MODEL_LABELS", "GLIBC_SINCOS_SHORT",
           "SIM_BASELINE"]
