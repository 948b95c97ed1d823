"""Premises of the equivalence arguments of ``make mutation`` (tests/mutation/survivors.py).

A surviving mutant counts as equivalent only if the argument's premise is pinned by a
test.  These tests check those premises on the generated simulator through the public
``simulate`` API, with hand-chosen states (no value is taken from the code under test).
"""

from __future__ import annotations

import re
import subprocess

import pytest
import sympy as sp

from maglev_sym.plants import plants
from maglev_sym.runtime.build import default_generated_dir, find_compiler
from maglev_sym.runtime.simulation import simulate
from maglev_sym.symbolic.flatness import derive


@pytest.mark.parametrize("controller", ["nested", "sliding"])
@pytest.mark.parametrize("reference", ["sine", "bezier"])
@pytest.mark.parametrize("x3", [0.0, 1e-300, -1e-300])
def test_zero_current_stops_before_the_sign_test(controller, reference, x3):
    """A step never starts at x3 = 0: p = 2 alpha1 x3 / (L sin^2 x1) is 0 there (below
    P_MIN > 0), the stage's check stops the run with status 4 before the loop records the
    sign of the current (``i_pos = x3 > 0``), so ``x3 > 0`` and ``x3 >= 0`` never differ
    where they are evaluated.  Also fails if the zero-current check were dropped."""
    res = simulate(controller, reference, (0.4, 0.0, x3), t_final=0.01, dt=1e-3)
    assert res.status == "zero_current"
    assert res.t_stop == 0.0 and len(res.t) == 0


@pytest.mark.parametrize("controller", ["nested", "sliding"])
def test_zero_gap_stops_before_the_sign_test(controller):
    """Likewise for the gap: at sin x1 = 0 the run stops with status 3 before the loop
    records the gap's sign (``g_pos = gap > 0``)."""
    res = simulate(controller, "sine", (0.0, 0.0, 1.0), t_final=0.01, dt=1e-3)
    assert res.status == "zero_air_gap"
    assert res.t_stop == 0.0 and len(res.t) == 0


_VALUES = ("0.0", "-0.0", "1.0", "-2.5", "1e-300", "INFINITY", "-INFINITY", "NAN")


def test_nominal_test_is_symmetric_in_its_two_vectors(tmp_path):
    """``maglev_sim_same(a, b, n)`` (which picks the nominal-model kernel) gives the same
    answer for (a, b) and (b, a), so swapping ``plant_sim`` and ``plant_ctrl`` in its call
    changes nothing.  Checked by compiling the committed function alone with a driver
    that tries every pair of 2-vectors over signed zeros, infinities and NaN."""
    text = (default_generated_dir() / "maglev_sim.c").read_text()
    m = re.search(r"^static int maglev_sim_same\(.*?^\}\n", text, re.S | re.M)
    assert m, "maglev_sim_same not found in generated/maglev_sim.c"
    vals = ", ".join(_VALUES)
    driver = f"""#include <math.h>
#include <stdio.h>
{m.group(0)}
int main(void)
{{
  static const double v[] = {{{vals}}};
  const int k = (int)(sizeof v / sizeof v[0]);
  int i, j, p, q, asym = 0, eq = 0, ne = 0;
  for (i = 0; i < k; ++i) for (j = 0; j < k; ++j) for (p = 0; p < k; ++p) for (q = 0; q < k; ++q) {{
    const double a[2] = {{v[i], v[j]}}, b[2] = {{v[p], v[q]}};
    const int ab = maglev_sim_same(a, b, 2), ba = maglev_sim_same(b, a, 2);
    asym += ab != ba;
    eq += ab;
    ne += !ab;
  }}
  printf("%d %d %d\\n", asym, eq, ne);
  return 0;
}}
"""
    src = tmp_path / "same.c"
    src.write_text(driver)
    exe = tmp_path / "same"
    subprocess.run([find_compiler(), "-std=c99", "-O2", str(src), "-o", str(exe), "-lm"],
                   check=True, capture_output=True)
    asym, eq, ne = map(int, subprocess.run([str(exe)], check=True, capture_output=True,
                                           text=True).stdout.split())
    assert asym == 0
    assert eq > 0 and ne > 0  # the driver exercises both answers


@pytest.mark.parametrize("where", ["params", "controller_params"])
@pytest.mark.parametrize("bad", [0.0, -0.0, float("nan"), float("inf"), -1.0, 1e-310])
def test_the_simulator_sees_only_positive_normal_parameters(where, bad):
    """Premise of 'plant_sim -> plant_ctrl in a nominal kernel's call': the nominal kernel
    is chosen when every value of the two vectors compares equal (a[i] < b[i] || a[i] >
    b[i] false); for positive normal doubles that means the same double, so the kernel
    reads the same numbers from either vector.  Zero, signed zero, NaN, inf, negative and
    subnormal values (the only ones where 'compares equal' and 'is the same' differ, or
    where NaN compares equal to anything) are refused before the C runs."""
    from maglev_sym.runtime.parameters import PAPER_PLANT

    with pytest.raises(ValueError, match="PlantParams.m"):
        simulate("sliding_bl", "bezier", (-0.1, 0.0, 1.4563), t_final=0.01, dt=1e-3,
                 **{where: PAPER_PLANT.replace(m=bad)})


def test_the_argued_survivors_name_the_lines_of_the_generated_file():
    """tests/mutation/survivors.py finds its lines in generated/maglev_sim.c (it raises if a
    pattern vanished), and every sign-test mutant of the loops that make mutation samples
    (tests/mutation/mutants.py) has its argument: a change of the generator that moves the
    lines cannot leave an argued equivalent behind as an unexplained survivor."""
    import sys
    from pathlib import Path

    mdir = Path(__file__).resolve().parent / "mutation"
    sys.path.insert(0, str(mdir))
    try:
        import mutants
        import survivors
    finally:
        sys.path.remove(str(mdir))
    text = (mdir.parents[1] / "generated" / "maglev_sim.c").read_text()
    lines = text.splitlines()
    signs = [m for m in mutants.c_mutants(mdir.parents[1])
             if m.what == "comparison > -> >="
             and re.search(r"\b(i_pos|g_pos) = (x|o)\[", lines[text.count("\n", 0, m.start)])]
    assert len(signs) >= 2  # i_pos and g_pos in the continuous-time loop
    missing = [m.ident for m in signs if m.ident not in survivors.WHY]
    assert not missing, missing


@pytest.mark.parametrize("name", sorted(plants()))
def test_the_current_gain_of_every_plant_is_nonzero_at_its_nominal_point(name):
    """Premise of the survivor ``derive: float(dsq) > 0 -> float(dsq) >= 0``: dsq, the
    coefficient of x_n^2 in F_n at the nominal point (F_n = dsq x_n^2 + ...), is nonzero
    for every registered plant (F_n depends on the current at all), so '>' and '>=' choose
    the same sign of W.  Computed here from the plant's own equations, not from derive."""
    plant = plants()[name]
    d = derive(plant)
    current = plant.state[-1].symbol
    nominal = {f.symbol: f.default for f in plant.params.fields}
    nominal.update({f.symbol: f.default for f in plant.state})
    fn = d.flat_map[-1]
    coeff = sp.diff(fn, current, 2).subs(nominal) / 2
    assert abs(float(coeff)) > 1e-12
