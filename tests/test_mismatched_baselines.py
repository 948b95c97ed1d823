"""The baseline controllers (linearizing, lqr, sliding_bl, and the stateful nested_integral
and super_twisting) with a controller model that
differs from the plant, continuous-time control, C against the Python twin.

``tests/test_mismatched_params.py`` does this for the paper's two controllers only, so
``plant_sim`` and ``plant_ctrl`` could be swapped in the call of a baseline's
mismatched-model kernel (``maglev_sim_pre_linearizing(plant_sim, plant_ctrl, ...)`` in
``maglev_simulate``) without a test failing (found by ``make mutation``).  The twin
(``backend="python"``) takes the two parameter sets by name, so it is an independent
check of which vector the C feeds to the controller and which to the plant.

Mutants killed: the two vectors swapped in each baseline's kernel call (general and
exact_l), the nominal kernel forced although the parameters differ.
"""

from __future__ import annotations

import numpy as np
import pytest
from model_errors import MODEL_ALL, MODEL_ALL_EXACT_L

from maglev_sym.controllers import controllers
from maglev_sym.runtime.parameters import PAPER_PLANT
from maglev_sym.runtime.simulation import simulate

P = PAPER_PLANT
MODEL = MODEL_ALL
#: the same errors with the inductance exact: the exact_l kernels (every controller but
#: the LQR, which has none: its general kernel again)
MODEL_EXACT_L = MODEL_ALL_EXACT_L
SIL_TOL = 1e-9  # C vs Python twin, as in test_simulation.py
#: (reference, x0, t_final) of a controller whose default run below does not suit: runs
#: that complete with the model error (the bezier runs from x1 = -0.1 reach x1 = 0 at
#: ~0.43 s, a singular crossing with L_c != L, zero_air_gap since the regular form
#: (docs/REPRODUCTION.md): they stop before it; super_twisting with this model error
#: leaves the reference after ~1.2 s)
SCENARIO = {"linearizing": ("bezier", (-0.1, 0.0, 1.4563), 0.4),
            "lqr": ("sine", (0.4, 0.0, 5.4655), 2.0),
            "sliding_bl": ("bezier", (-0.1, 0.0, 1.4563), 0.4),
            "nested_integral": ("sine", (0.4, 0.0, 5.4655), 2.0)}
#: every other registered controller: the sine from rest at its start for 1 s (every one
#: completes it with MODEL; lqi and linearizing_integral's kernel calls swapped survived
#: make mutation when this file listed the controllers by hand)
DEFAULT = ("sine", (0.4, 0.0, 5.4655), 1.0)
#: the paper's two controllers: tests/test_mismatched_params.py
PAPER = ("nested", "sliding")
CASES = [(name, *SCENARIO.get(name, DEFAULT)) for name in controllers() if name not in PAPER]


@pytest.mark.parametrize("model", [MODEL, MODEL_EXACT_L], ids=["general", "exact_l"])
@pytest.mark.parametrize("controller,reference,x0,t_final", CASES)
def test_baseline_with_model_error_matches_python_twin(controller, reference, x0, t_final,
                                                       model):
    kw = dict(t_final=t_final, dt=1e-3)
    MODEL = model
    c = simulate(controller, reference, x0, controller_params=MODEL, **kw)
    p = simulate(controller, reference, x0, controller_params=MODEL, backend="python", **kw)
    assert c.completed, c.status
    assert p.status == c.status and len(p.t) == len(c.t)
    assert np.max(np.abs(c.x - p.x)) <= SIL_TOL
    assert np.max(np.abs(c.u - p.u)) <= 1e2 * SIL_TOL
    # the model error matters: a swapped or ignored vector cannot hide within the tolerance
    swapped = simulate(controller, reference, x0, params=MODEL, controller_params=P, **kw)
    nominal = simulate(controller, reference, x0, **kw)
    for other in (swapped, nominal):
        k = min(len(other.t), len(c.t))
        assert np.max(np.abs(other.x[:k] - c.x[:k])) > 1e-4
