"""The sweep analyses cover every registered controller, and a sweep accepts each
controller's own gain domain.

* ``swept_controllers`` is the registry, and the robustness and sampled-data
  configurations have one entry per controller and start (kills a hand-typed pair).
* A gain declared without ``positive`` (the LQR's k_x1 is negative by design) expands;
  a positive gain <= 0 is still refused naming the axis (kills both the old blanket
  positivity check and no check at all).
"""

from __future__ import annotations

import pytest

from maglev_sym.analysis import robustness
from maglev_sym.analysis import sweeps as A
from maglev_sym.controllers import controllers
from maglev_sym.sweeps import Sweep, expand, values


def test_the_analyses_cover_the_registry():
    reg = tuple(controllers())
    assert A.swept_controllers() == reg
    cfgs = robustness.configs(1.16)
    for c in reg:
        assert sum(1 for _, ctrl, start, *_ in cfgs if ctrl == c and "gain.omega" not in start) == 2
    assert sum(1 for _, _, start, *_ in cfgs if "gain.omega" in start) == 1
    assert len({name for name, *_ in cfgs}) == len(cfgs)  # one table file per configuration


def test_a_gain_without_a_sign_constraint_may_be_negative():
    t = expand(Sweep(controller="lqr", reference="sine", t_final=0.01,
                     axes={"gain.k_x1": values(-1.0, -0.5)}))
    assert list(t["gain.k_x1"]) == [-1.0, -0.5]
    with pytest.raises(ValueError, match="gain.K"):
        expand(Sweep(controller="nested", reference="sine", t_final=0.01,
                     axes={"gain.K": values(-1.0)}))
