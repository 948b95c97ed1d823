"""The defaults of ``simulate`` run a scenario that completes (issue 24, item 5).

``maglev_sym.simulate()`` and ``maglev-sym simulate`` with nothing given run the sine
reference from rest at the reference's start: x0 = ``equilibrium_state(y*(0))`` of the
simulated plant's parameters.  They used to start from the paper's printed x0 and stop
at 1.15 s (exit 3); that start is still one argument away (``x0=`` / ``--x0``), labelled
in the docstring and the help, and every explicit argument means what it meant.

Each docstring names the mutant the test kills.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import maglev_sym as ms
from maglev_sym.controllers import controllers
from maglev_sym.plants import default_plant, plants
from maglev_sym.references import REFERENCES


def _assert_at_rest_on_the_reference(res, plant=None, params=None):
    y0 = float(res.x1_ref[0])
    np.testing.assert_allclose(res.x[0], ms.equilibrium_state(y0, params, plant),
                               rtol=1e-13, atol=0)


@pytest.mark.parametrize("plant", list(plants()))
def test_the_defaults_complete_from_rest_on_the_reference(plant):
    """Kills the paper's printed x0 as the default (it stops at 1.15 s) and a default
    that is not the equilibrium at the reference's start (every plant: no table by
    name)."""
    res = ms.simulate(plant=plant)
    assert res.completed, (res.status, res.t_stop)
    assert res.t[-1] == pytest.approx(10.0)
    _assert_at_rest_on_the_reference(res, plant)


@pytest.mark.parametrize("controller", list(controllers()))
def test_every_controller_completes_from_the_default_state(controller):
    """Kills a default scenario that only the nested controller survives (the Bezier from
    rest at -0.1 rad takes the LQR through the zero air gap)."""
    res = ms.simulate(controller)
    assert res.completed, (controller, res.status, res.t_stop)


@pytest.mark.parametrize("reference", list(REFERENCES))
def test_the_default_state_follows_the_reference_and_its_parameters(reference):
    """Kills a default x0 computed once for the default reference (or its default
    parameters): each reference starts at rest at its own y*(0)."""
    res = ms.simulate(reference=reference, t_final=0.01)
    _assert_at_rest_on_the_reference(res)
    field = REFERENCES[reference].vector.names[0]
    refp = REFERENCES[reference].dataclass().replace(**{field: 0.3})
    moved = ms.simulate(reference=reference, reference_params=refp, t_final=0.01)
    assert moved.x1_ref[0] != res.x1_ref[0]
    _assert_at_rest_on_the_reference(moved)


def test_the_default_state_is_at_rest_for_the_simulated_plant():
    """A heavier plant needs more current: kills a default x0 of the nominal parameters
    when ``params`` is given (the controller's ``controller_params`` do not move it)."""
    heavy = ms.PlantParams().perturbed(m=0.1)
    res = ms.simulate(params=heavy, controller_params=ms.PlantParams(), t_final=0.01)
    _assert_at_rest_on_the_reference(res, params=heavy)
    assert res.x[0, 2] > ms.simulate(t_final=0.01).x[0, 2]


def test_the_papers_start_is_one_argument_away_and_unchanged():
    """Kills an explicit x0 or reference overridden by the new defaults: the paper's
    printed start on its Bezier still stops with zero_current at 1.15 s."""
    paper = default_plant().initial_state
    res = ms.simulate(reference="bezier", x0=paper)
    assert res.status == "zero_current" and res.t_stop == pytest.approx(1.15, abs=0.01)
    np.testing.assert_array_equal(res.x[0], paper)
    assert "paper" in ms.simulate.__doc__ and "initial_state" in ms.simulate.__doc__


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "maglev_sym", "simulate", *args],
                          capture_output=True, text=True, timeout=600)


def test_the_command_line_defaults_are_the_apis(tmp_path):
    """``maglev-sym simulate`` with no option exited 3 at 1.15 s; kills a CLI default
    that differs from the API's (start and outcome)."""
    csv = tmp_path / "run.csv"
    p = _cli("--csv", str(csv))
    assert p.returncode == 0, p.stderr
    row0 = np.loadtxt(csv, delimiter=",", skiprows=1, max_rows=1)
    api = ms.simulate()
    np.testing.assert_allclose(row0[1:4], api.x[0], rtol=1e-11)
    assert row0[5] == pytest.approx(api.x1_ref[0], rel=1e-11)


def test_the_command_line_default_follows_set_plant():
    """Kills a CLI default x0 of the nominal plant under ``--set plant.m=0.1`` (the API's
    default is at rest for the simulated plant)."""
    p = _cli("--t-final", "0.01", "--set", "plant.m=0.1", "--csv", "-")
    assert p.returncode == 0, p.stderr
    row0 = np.loadtxt(p.stdout.splitlines()[1:2], delimiter=",")
    api = ms.simulate(params=ms.PlantParams().perturbed(m=0.1),
                      controller_params=ms.PlantParams(), t_final=0.01)
    np.testing.assert_allclose(row0[1:4], api.x[0], rtol=1e-11)


def test_the_help_labels_the_default_and_the_papers_start():
    """Kills a help that still calls the paper's x0 the default, or that hides it."""
    p = _cli("--help")
    text = " ".join(p.stdout.split())
    paper = " ".join(f"{v:g}" for v in default_plant().initial_state)
    assert f"--x0 {paper}" in text and "the paper's printed start" in text
    assert "at rest at the reference's start" in text
    assert "(default: sine)" in text


def test_a_default_state_that_does_not_exist_is_a_value_error():
    """A sine centred where no current holds the beam (cos x1 < 0): kills a default x0
    of NaN current handed to the C, or a message that does not say to give x0."""
    with pytest.raises(ValueError, match=r"x0: the default, at rest at the reference's "
                                         r"start 2, does not exist .*give x0"):
        ms.simulate(reference_params=ms.SineReference(c=2.0), t_final=0.01)
    res = ms.simulate(reference_params=ms.SineReference(c=2.0), t_final=0.01,
                      x0=(0.4, 0.0, 5.0))  # an explicit x0 still runs
    assert len(res.t) == 11
