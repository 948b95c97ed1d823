"""Every controller function refuses |p| < P_MIN exactly where the hand-derived p says so.

``make mutation`` (held-out sample, seed 16) found that a wrong input gain p in the
auxiliary output of ``maglev_sliding_surface`` survived: only its domain check uses it
(status 4, zero current), and no test put a point next to that boundary.  Here p is
derived by hand from the plant (1): F3 = alpha1 x3^2 / sin^2 x1 - alpha2 cos x1 with
alpha1 = Ce / (J l^2), and x3' = (u - R x3) / L, so p = dF3'/du = 2 alpha1 x3 / (L sin^2 x1).
Points at 0.9 and 1.1 times the threshold |p| = P_MIN must give status 4 and 0.

Mutants killed: a wrong p (or a wrong threshold comparison) in the wrapper of any
controller or certificate function.
"""

from __future__ import annotations

import numpy as np
import pytest
from model_errors import MODEL_ALL, MODEL_ALL_EXACT_L

from maglev_sym.controllers import controllers
from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SlidingGains
from maglev_sym.runtime.simulation import simulate

P_MIN = 1e-6  # MAGLEV_P_MIN, the declared threshold (maglev_sym/plants/beam_balance.py)
FUNCTIONS = {"nested": NestedGains(), "nested_lyapunov": NestedGains(),
             "sliding": SlidingGains(), "sliding_surface": SlidingGains()}


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
@pytest.mark.parametrize("x1", [0.3, 0.9, -0.6])
def test_status_4_exactly_below_the_hand_derived_input_gain(lib, name, x1):
    """Kills a wrong p in a wrapper's zero-current check (status 4 at the wrong current)."""
    p = PAPER_PLANT
    a1 = p.Ce / (p.J * p.l**2)
    x3_edge = P_MIN * p.L * np.sin(x1) ** 2 / (2 * a1)  # |p(x3_edge)| = P_MIN
    ref = np.array([0.2, 0.1, -0.3, 0.05])
    g = FUNCTIONS[name].as_array()
    for sign in (1.0, -1.0):
        below, _ = lib.call_status(name, [x1, 0.3, sign * 0.9 * x3_edge], ref, p.as_array(), g)
        above, _ = lib.call_status(name, [x1, 0.3, sign * 1.1 * x3_edge], ref, p.as_array(), g)
        assert (below, above) == (4, 0), (name, x1, sign)


#: the nominal kernel, and the exact_l and general kernels of the model-error tests
KERNELS = {"nominal": None, "exact_l": MODEL_ALL_EXACT_L, "general": MODEL_ALL}


@pytest.mark.parametrize("kernel", sorted(KERNELS))
@pytest.mark.parametrize("name", sorted(controllers()))
def test_the_simulator_stops_exactly_below_the_hand_derived_input_gain(name, kernel):
    """The same boundary in the generated simulator, for every registered controller and
    each of its three kernels (nominal, exact_l, general model): a start at 0.9 times the
    edge current stops at once with zero_current, one at 1.1 times does not.  p is the
    controller model's (the simulator checks the law it applies).  Kills a wrong p in a
    stage kernel: stage_sliding's p = q17 x3 / |sin x1| -> q17 / x3 / |sin x1| survived
    make mutation (the general kernel ran no start near the boundary)."""
    model = KERNELS[kernel]
    ctrl = model if model is not None else PAPER_PLANT
    x1 = 0.4
    a1 = ctrl.Ce / (ctrl.J * ctrl.l**2)
    edge = P_MIN * ctrl.L * np.sin(x1) ** 2 / (2 * a1)
    kw = dict(t_final=0.01, dt=1e-3) | ({} if model is None else {"controller_params": model})
    below = simulate(name, "sine", (x1, 0.0, 0.9 * edge), **kw)
    above = simulate(name, "sine", (x1, 0.0, 1.1 * edge), **kw)
    assert below.status == "zero_current" and len(below.t) == 0, below.status
    assert above.status != "zero_current", above.status
