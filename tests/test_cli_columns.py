"""The CLI's CSV, column by column, and its stop time against independent references (issue 15).

``tests/test_cli.py`` checks the header and the first state row only, so swapping two
columns (u and x1_ref) or writing a column of the wrong run passed.  Here every column
of ``maglev-sym simulate --csv`` is compared with :func:`maglev_sym.simulate` *and* with
independent values: the time grid k dt, x1_ref from the reference formula typed in by
hand (``tests/independent.py``), u from the C API controller at the logged state.
The stop time of the paper's initial state (the "t = 1.15" of the README) is checked
against an independent integration: scipy's DOP853 on the plant (1) typed in by hand,
u from the C API, stopped when the current reaches zero.

Mutants killed: any two CSV columns swapped or a column dropped, u logged at the wrong
stage, the reference logged at the wrong time, a wrong stop time printed.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from independent import bezier_reference, plant_rhs, sine_reference
from scipy.integrate import solve_ivp

from maglev_sym.controllers import get_controller
from maglev_sym.runtime.parameters import PAPER_PLANT, BezierReference, NestedGains, SineReference
from maglev_sym.runtime.simulation import simulate

X0 = (0.4, 0.5, 5.4655)
CSV_RTOL = 1e-11  # the CSV is written with %.12g


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "maglev_sym", *args], capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize("controller", ["nested", "sliding"])
def test_every_csv_column_equals_the_api_and_independent_values(tmp_path, lib, controller):
    """Kills column swaps (u <-> x1_ref, x1 <-> x2, ...): each column has its own check."""
    csv = tmp_path / "run.csv"
    dt, t_final = 1e-3, 1.0
    p = _cli("simulate", "--controller", controller, "--reference", "sine", "--x0",
             *map(str, X0), "--t-final", str(t_final), "--dt", str(dt), "--csv", str(csv))
    assert p.returncode == 0, p.stderr
    assert csv.read_text().splitlines()[0] == "t,x1,x2,x3,u,x1_ref"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    res = simulate(controller, "sine", X0, t_final=t_final, dt=dt)
    assert data.shape == (len(res.t), 6)
    cols = dict(zip(["t", "x1", "x2", "x3", "u", "x1_ref"], data.T))
    api = {"t": res.t, "x1": res.x[:, 0], "x2": res.x[:, 1], "x3": res.x[:, 2], "u": res.u,
           "x1_ref": res.x1_ref}
    for name, col in cols.items():
        np.testing.assert_allclose(col, api[name], rtol=CSV_RTOL, atol=1e-300, err_msg=name)
    # independent of simulate(): the time grid, the reference formula, the controller
    np.testing.assert_allclose(cols["t"], np.arange(len(data)) * dt, rtol=0, atol=1e-12)
    s = SineReference()
    r = sine_reference(cols["t"], s.c, s.a, s.w)
    np.testing.assert_allclose(cols["x1_ref"], r[:, 0], rtol=CSV_RTOL, atol=1e-14)
    x = data[:, 1:4]
    gains = get_controller(controller).gains_dataclass().as_array()  # the paper's defaults
    u, _ = lib.batch(controller, x, r, PAPER_PLANT.as_array(), gains)
    # u of the CSV is the input at the step start, i.e. the controller at the logged state;
    # rounding x to 12 digits moves u by at most |du/dx| 1e-12 |x|
    np.testing.assert_allclose(cols["u"], u[:, 0], rtol=1e-6, atol=1e-6)


def test_stop_time_of_the_papers_start_matches_an_independent_integration(tmp_path, lib):
    """The README's t = 1.15 s, from scipy instead of from the code: kills a wrong stop time
    (e.g. t_stop of the previous step, or of the step end instead of the stage)."""
    b, G, P = BezierReference(), NestedGains().as_array(), PAPER_PLANT.as_array()

    def rhs(t, x):
        r = bezier_reference(t, b.x_i, b.x_f, b.t_i, b.t_f)[0]
        return plant_rhs(x, lib.call("nested", x, r, P, G)[0], PAPER_PLANT)

    def current_zero(t, x):
        # 1 mA: the current then falls at ~ 3 kA/s (measured: the event time moves by
        # 3.5e-7 s from 10 mA to 1 mA), and below ~ 1e-5 A the controller is undefined
        return x[2] - 1e-3

    current_zero.terminal, current_zero.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10.0), (-0.1, 0.0, 0.5), method="DOP853", rtol=1e-10,
                    atol=1e-12, events=current_zero)
    assert sol.status == 1  # the event, not the end of the horizon
    t_event = float(sol.t_events[0][0])
    dt = 1e-3
    p = _cli("simulate", "--controller", "nested", "--reference", "bezier", "--x0", "-0.1", "0",
             "0.5", "--t-final", "10", "--dt", str(dt), "--csv", str(tmp_path / "paper.csv"))
    assert p.returncode == 3
    m = re.search(r"stopped at t = ([0-9.eE+-]+) s: zero_current", p.stderr)
    assert m, p.stderr
    t_cli = float(m.group(1))
    # the C detects the crossing at an RK4 stage, within one step after the true time
    assert t_event - 1e-9 <= t_cli <= t_event + dt
    data = np.loadtxt(tmp_path / "paper.csv", delimiter=",", skiprows=1)
    assert data[-1, 0] <= t_event  # nothing logged after the current reached zero
