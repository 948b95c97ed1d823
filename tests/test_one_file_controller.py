"""A controller is one file: the acceptance test of the controller registry.

A temporary copy of the repository gets three controllers dropped in, with no other edit
(no test edited either): a copy of the sliding-mode module under a new name, the example
of docs/EXTENDING.md as written, and a cascade of its own structure written from that page
(``tests/probes/cascade.py``: PD on the flat output, the flat inverse to a current
set-point, a current loop).  Then ``codegen`` must generate them for every plant, and:

* the C simulator, the Python twin and the CLI run the copy bitwise equal to the sliding
  mode (any layer keeping a hand-written list of controllers fails this);
* the cascade runs in C, in the twin and from the CLI, and the test files that iterate the
  registries pass on the copy (:data:`REGISTRY_TESTS`), covering the new controllers'
  functions of every plant with no edit.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CASCADE = REPO / "tests" / "probes" / "cascade.py"

pytestmark = pytest.mark.slow

#: the test files (or tests) that iterate the registries, so that a new controller is
#: covered by them with no edit: parity and statuses of every function of every plant
#: (test_parity, test_status_codes), the runtime limits (test_limited), the dataclasses
#: and the C ABI by name (test_registry), the simulator's loops (one per controller and
#: reference), the bindings' first invalid id, the CLI's choices and the sweeps' analyses.
#: Not here: the files that test named controllers' own properties, and the compile,
#: embedded and packaging files (minutes; run by the hand-run `make test` on a copy).
REGISTRY_TESTS = ["tests/test_parity.py", "tests/test_status_codes.py", "tests/test_limited.py",
                  "tests/test_registry.py",
                  "tests/test_simulation.py::test_a_run_stopped_at_t0_has_nan_error_metrics",
                  "tests/test_inputs.py::test_bindings_simulator_calls_check_shapes_and_counts",
                  "tests/test_cli.py::test_simulate_choices_are_the_registries",
                  "tests/test_sweep_registry.py::test_the_analyses_cover_the_registry"]

PROBE = textwrap.dedent("""
    import numpy as np
    import maglev_sym as ms
    from maglev_sym.controllers import controller_id, controllers

    assert list(controllers())[:2] == ["nested", "sliding"], list(controllers())
    assert "sliding_copy" in controllers() and controller_id("sliding_copy") == 2
    # the example of docs/EXTENDING.md, dropped in as written, runs too
    ex = ms.simulate("my_ctrl", "sine", (0.4, 0.0, 5.4655), t_final=16.0)
    assert ex.completed and ex.metrics["final_error"] < 1e-3, ex.metrics
    for backend, tf in (("c", 4.0), ("python", 0.3)):
        for ref, x0 in (("sine", (0.4, 0.0, 5.4655)), ("bezier", (-0.1, 0.0, 1.4563))):
            kw = dict(x0=x0, t_final=tf, dt=1e-3, backend=backend)
            a = ms.simulate("sliding", ref, **kw)
            b = ms.simulate("sliding_copy", ref, **kw)
            assert a.status == b.status == "completed", (a.status, b.status)
            for f in ("t", "x", "u", "x1_ref", "energy"):
                assert np.array_equal(getattr(a, f), getattr(b, f)), (backend, ref, f)
            # and the copy is a different controller than the nested one
            n = ms.simulate("nested", ref, **kw)
            assert not np.array_equal(n.u, b.u)
    # the cascade: it tracks the sine, and the twin follows the C
    kw = dict(x0=(0.4, 0.0, 5.4655), dt=1e-3)
    c = ms.simulate("cascade", "sine", t_final=16.0, **kw)
    assert c.completed and c.metrics["final_error"] < 2e-2, c.metrics
    c, p = (ms.simulate("cascade", "sine", t_final=0.5, backend=b, **kw) for b in ("c", "python"))
    assert c.completed and p.completed and np.allclose(c.x, p.x, rtol=1e-9, atol=1e-11)
    print("probe ok")
""")


def _copy_repo(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_file():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """The repository's copy with the three controllers dropped in and codegen run; and a
    runner of ``python <args>`` in it."""
    root = tmp_path_factory.mktemp("one_file")
    copy = root / "repo"
    _copy_repo(copy)
    ctrl_dir = copy / "maglev_sym" / "controllers"
    text = (ctrl_dir / "sliding.py").read_text()
    assert text.count('name="sliding"') == 1
    (ctrl_dir / "sliding_copy.py").write_text(text.replace('name="sliding"', 'name="sliding_copy"'))
    doc = (REPO / "docs" / "EXTENDING.md").read_text()
    (ctrl_dir / "my_ctrl.py").write_text(re.search(r"```python\n(.*?)```", doc, re.S).group(1))
    shutil.copy2(CASCADE, ctrl_dir / "cascade.py")
    env = dict(os.environ, PYTHONPATH=str(copy), MAGLEV_SYM_BUILD_DIR=str(root / "cache"),
               MAGLEV_SYM_GENERATED=str(copy / "generated"))

    def run(*args):
        proc = subprocess.run([sys.executable, *args], cwd=copy, env=env, capture_output=True,
                              text=True, timeout=1800)
        assert proc.returncode == 0, proc.stdout[-5000:] + proc.stderr[-5000:]
        return proc

    run("-m", "maglev_sym", "codegen", "--out", "generated")
    return copy, run


def test_copy_of_a_controller_module_runs_everywhere_with_no_other_edit(copy):
    copy, run = copy
    header = (copy / "generated" / "maglev.h").read_text()
    assert "maglev_stage_sliding_copy(" in header and "maglev_sliding_copy_surface(" in header
    assert "#define MAGLEV_CTRL_SLIDING_COPY 2" in (copy / "generated" / "maglev_sim.h").read_text()
    assert "probe ok" in run("-c", PROBE).stdout
    common = ["--reference", "sine", "--x0", "0.4", "0", "5.4655", "--t-final", "2"]
    for name in ("sliding", "sliding_copy", "cascade"):
        run("-m", "maglev_sym", "simulate", "--controller", name, *common, "--csv", f"{name}.csv")
    a, b = (copy / "sliding.csv").read_bytes(), (copy / "sliding_copy.csv").read_bytes()
    assert len(a.splitlines()) == 2002 and a == b
    assert len((copy / "cascade.csv").read_bytes().splitlines()) == 2002


def test_a_controller_of_its_own_structure_passes_the_registry_tests_unedited(copy):
    """The cascade (and the two others) in every plant's library, then the registry-
    iterating test files run on the copy as they are: each of them covers the cascade."""
    copy, run = copy
    for stem, prefix in (("maglev", "maglev_"), ("ball", "ball_")):
        header = (copy / "generated" / f"{stem}.h").read_text()
        for fn in ("cascade", "cascade_lyapunov", "stage_cascade", "cascade_limited"):
            assert f"int {prefix}{fn}(" in header, (stem, fn)
    out = run("-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", "-rA",
              *REGISTRY_TESTS).stdout
    passed = [line for line in out.splitlines() if line.startswith("PASSED")]
    assert not [line for line in out.splitlines() if line.startswith(("FAILED", "ERROR"))]
    for file in ("test_parity", "test_status_codes", "test_limited"):
        hits = [line for line in passed if file in line and "cascade" in line]
        assert len(hits) >= 4, (file, len(hits))
    assert any("test_registry" in line for line in passed)
