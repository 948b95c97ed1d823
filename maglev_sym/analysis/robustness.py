"""Robustness to plant-parameter error: Monte Carlo and one-at-a-time errors in Ce, m, L
and R of the simulated plant, the controller keeping the nominal values, from every
start/controller configuration (:func:`configs`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sweeps import uniform, values
from ..symbolic.equilibrium import equilibrium_current
from .sweeps import PAPER_X0, PLANT_ERR, SweepRunner, slug, sweep_of, swept_controllers

__all__ = ["Robustness", "configs", "robustness"]


@dataclass
class Robustness:
    """Monte Carlo and one-at-a-time plant errors for each start/controller configuration."""

    omega_sine: float
    i_eq: float
    i_eq04: float
    #: (name, controller, start axes, colour, line style)
    configs: list
    mc: int
    levels: tuple
    oat: tuple
    deltas: np.ndarray  # the one-at-a-time grid of relative errors
    mc_res: dict  # (name, level) -> table
    oat_res: dict  # (name, parameter) -> table


def configs(omega_sine: float) -> list:
    """The start/controller configurations of the robustness analysis: every registered
    controller from the two starts, and the time-scaled nested controller from the paper's
    x0 (colour: the controller; line style: the start)."""
    s1 = {"x1_0": 0.4, "x3_0": equilibrium_current(0.4)}
    s2 = {"x1_0": PAPER_X0[0], "x3_0": equilibrium_current(PAPER_X0[0])}
    ctrl = swept_controllers()
    colour = {c: f"C{i % 10}" for i, c in enumerate(ctrl)}
    out = [(f"{c}, on reference", c, s1, colour[c], "-") for c in ctrl]
    out += [(f"{c}, x1(0)=-0.1 eq.", c, s2, colour[c], "--") for c in ctrl]
    out.append((f"nested w={omega_sine:.2f}, paper x0", "nested",
                {"x1_0": PAPER_X0[0], "x3_0": PAPER_X0[2], "gain.omega": omega_sine},
                "k", ":"))
    return out


def robustness(runner: SweepRunner, omega_sine: float) -> Robustness:
    """Plant-parameter errors (Ce, m, L, R), nominal controller, sinusoid."""
    mc, levels, oat = runner.p["mc"], runner.p["levels"], runner.p["oat"]
    cfgs = configs(omega_sine)
    mc_res = {}
    for name, ctrl, start, _, _ in cfgs:
        for lvl in levels:
            ax = dict(start, **{f"plant.{p}": uniform(-lvl, lvl) for p in PLANT_ERR})
            mc_res[name, lvl] = runner.run(sweep_of("sine", controller=ctrl, samples=mc, seed=2026,
                                                    axes=ax), f"robust_{slug(name)}_{lvl:g}")
    d = np.array(sorted({0.0, *oat, *(-v for v in oat)}))
    oat_res = {}
    for name, ctrl, start, _, _ in cfgs:
        for p in PLANT_ERR:
            oat_res[name, p] = runner.run(sweep_of("sine", controller=ctrl,
                                                   axes=dict(start, **{f"plant.{p}": values(*d)})),
                                          f"oat_{slug(name)}_{p}")
    return Robustness(omega_sine, equilibrium_current(PAPER_X0[0]), equilibrium_current(0.4),
                      cfgs, mc, levels, oat, d, mc_res, oat_res)
