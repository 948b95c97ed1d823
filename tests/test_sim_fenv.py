"""The simulator's stops on the singular set raise no floating-point exception.

A C harness, compiled here against ``generated/maglev_sim.c`` and ``maglev.c`` with the
library's strict flags, runs ``maglev_simulate`` into the zero air gap (sin x1 = 0) and
the zero current (p = 0, and the zero-current monitor mid-run) and reports, per run, the
stop status, ``metrics[4]`` (t_stop), the rows written and whether the run raised
``FE_DIVBYZERO`` or ``FE_INVALID`` (``fetestexcept``) or set ``errno``.  The inlined
stage kernels must test the gap, then the input gain p, before the divisions by
sin^2 x1 and by p they protect (docs/C_CONTRACT.md).  No time is measured.

Mutant killed: the stage kernel printed unguarded (``print_kernel`` instead of
``print_guarded_kernel`` in ``simulator.kernels.render_kernels``: every stage evaluated, then
checked), which raises FE_DIVBYZERO on the runs that start at x1 = 0 or x3 = 0 (checked
on the pre-fix tree: 40 of the 48 start-on-the-singular-set rows flagged, among them
every x1 = 0 row).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from maglev_sym.controllers import controllers
from maglev_sym.embedded.compile_cache import compile_object, link
from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

REPO = Path(__file__).resolve().parents[1]
GEN = REPO / "generated"
OK, SINGULAR, LOW_GAIN = 0, 3, 4
COMPILERS = [c for c in dict.fromkeys([find_compiler(), "clang"]) if shutil.which(c)]
PLANT = [9.9081e-06, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5]  # the paper's (C order)
#: the controller's model 1 % off in L (the general, not the nominal, loop)
PLANT_OFF = PLANT[:6] + [PLANT[6] * 1.01] + PLANT[7:]
X_EQ = [0.4, 0.0, 5.4655]  # the paper's equilibrium at x1 = 0.4 (tests/test_cli.py)
REFS = {"bezier": [-0.1, 0.4, 0.0, 7.0], "sine": [0.4, 0.1, 0.7853981633974483]}


def _cases():
    """(label, controller id, reference id, x0, plant_ctrl, refp, dt, n_steps, status,
    t_stop or None)."""
    out = []
    for ci, (name, c) in enumerate(controllers().items()):
        gains = [f.default for f in c.gains.fields]
        for ri, (rname, refp) in enumerate(REFS.items()):
            for model, pc in (("nominal", PLANT), ("mismatched", PLANT_OFF)):
                tag = f"{name}/{rname}/{model}"
                # start on the singular set: sin x1 = 0, then x3 = 0 (p = 0)
                out.append((f"{tag}: x1 = 0", ci, ri, [0.0, 0.0, 1.0], pc, gains, refp,
                            1e-3, 10, SINGULAR, 0.0))
                out.append((f"{tag}: x3 = 0", ci, ri, [0.4, 0.0, 0.0], pc, gains, refp,
                            1e-3, 10, LOW_GAIN, 0.0))
    # mid-run: the zero-current monitor (tests/test_cli.py: t = 1.15 s)
    nested = [f.default for f in controllers()["nested"].gains.fields]
    out.append(("nested: paper x0 (-0.1, 0, 0.5), Bezier", 0, 0, [-0.1, 0.0, 0.5], PLANT,
                nested, REFS["bezier"], 1e-3, 10000, LOW_GAIN, None))
    return out


def _arr(v) -> str:
    return "{" + ", ".join(float(x).hex() for x in v) + "}"


def _harness(cases) -> str:
    C = ["#include <errno.h>", "#include <fenv.h>", "#include <math.h>", "#include <stdio.h>",
         '#include "maglev_sim.h"', "", "int main(void)", "{",
         "  double met[MAGLEV_NMETRICS];", "  long rows;", "  int s;", "  int dz;", "  int inv;",
         "  int er;",
         "  /* positive control: the harness sees a division by zero */",
         "  { volatile double z = 0.0; volatile double q; feclearexcept(FE_ALL_EXCEPT);",
         "    q = 1.0 / z; (void)q;",
         '    printf("control|%d\\n", fetestexcept(FE_DIVBYZERO) != 0); }']
    for k, (_, ci, ri, x0, pc, gains, refp, dt, n, _, _) in enumerate(cases):
        C += ["  {", f"    const double x0[] = {_arr(x0)};", f"    const double ps[] = {_arr(PLANT)};",
              f"    const double pc[] = {_arr(pc)};", f"    const double g[] = {_arr(gains)};",
              f"    const double r[] = {_arr(refp)};", "    feclearexcept(FE_ALL_EXCEPT);",
              "    errno = 0;",
              f"    s = maglev_simulate({ci}, {ri}, x0, ps, pc, g, r, {float(dt).hex()}, {n}L, 0L,",
              "                        MAGLEV_NO_LIMIT, NULL, NULL, NULL, NULL, NULL, &rows, met);",
              "    dz = fetestexcept(FE_DIVBYZERO) != 0;", "    inv = fetestexcept(FE_INVALID) != 0;",
              "    er = errno;",
              f'    printf("{k}|%d|%d|%d|%d|%a|%ld\\n", s, dz, inv, er, met[4], rows);', "  }"]
    return "\n".join(C + ["  return 0;", "}", ""])


@pytest.fixture(scope="module", params=COMPILERS)
def runs(request, tmp_path_factory):
    cc = request.param
    d = tmp_path_factory.mktemp(f"simfenv_{cc}")
    cases = _cases()
    (d / "h.c").write_text(_harness(cases))
    # the simulator and the API with the library's strict flags: the compile cache's
    # objects, shared with the warnings and C-contract tests
    lib = [*STRICT_FLAGS, f"-I{GEN}"]
    objs = [compile_object(cc, d / "h.c", [f for f in lib if f != "-pedantic"])]
    objs += [compile_object(cc, GEN / src, lib) for src in ("maglev_sim.c", "maglev.c")]
    exe = link(cc, objs, [], "h").path
    lines = subprocess.run([str(exe)], check=True, capture_output=True,
                           text=True).stdout.splitlines()
    return cc, cases, lines[0].split("|"), [ln.split("|") for ln in lines[1:]]


def test_harness_sees_a_division_by_zero(runs):
    """Positive control: a harness blind to the flags would pass the test below."""
    assert runs[2][1] == "1"


def test_stops_on_the_singular_set_raise_no_fp_exception(runs):
    """Every run stops with its status (zero_air_gap 3, zero_current 4) at its time,
    without FE_DIVBYZERO, FE_INVALID or errno."""
    cc, cases, _, rows = runs
    assert len(rows) == len(cases)
    bad = []
    for (what, *_, status, t_stop), row in zip(cases, rows):
        s, dz, inv, er = (int(v) for v in row[1:5])
        t = float.fromhex(row[5])
        if s != status or dz or inv or er or (t_stop is not None and t != t_stop):
            bad.append(f"{what}: status {s} (want {status}), t_stop {t} (want {t_stop}), "
                       f"FE_DIVBYZERO {dz}, FE_INVALID {inv}, errno {er}")
    assert not bad, f"{cc}:\n" + "\n".join(bad)


def test_the_mid_run_stops_happen_mid_run(runs):
    """The mid-run case does run (rows logged, t_stop > 0.5 s): it exercises the loop's
    stage checks, not only the first evaluation.  (A mid-run stop on the zero gap needs
    |sin x1| < SIN_MIN at an RK4 stage: a rest-to-rest Bezier into x1 = 0 completes.)"""
    _, cases, _, rows = runs
    for (what, *_, t_stop), row in zip(cases, rows):
        if t_stop is None:
            assert float.fromhex(row[5]) > 0.5 and int(row[6]) > 500, what
