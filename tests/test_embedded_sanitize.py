"""The sanitizer driver and the fuzzer (``maglev_sym.embedded.sanitize`` / ``.fuzz``).

* the driver passes under ASan + UBSan on the generated API and covers every function;
* it catches bugs injected into the generated wrappers: one mutated copy of
  ``maglev.c`` carries every injected bug behind a runtime switch (``MAGLEV_INJECT=k``
  selects bug k, 0 none), so the five mutants cost one compile of that file and five
  runs of the driver, which links the cached objects of the driver and the float API;
* the fuzzer runs, and its replay counts every manifest function, variant and form.

Skipped, with the reason, when the host compiler cannot build sanitizer / libFuzzer
programs (CI installs clang and libclang-rt).
"""

from __future__ import annotations

import json
import re
import shutil

import pytest

from maglev_sym.embedded import api
from maglev_sym.embedded.toolchain import generated_dir

pytestmark = pytest.mark.slow  # compiles and runs harnesses: scheduled first


def _sanitizer_cc():
    from maglev_sym.embedded.sanitize import sanitizer_compiler

    cc = sanitizer_compiler()
    if cc is None:
        pytest.skip("the host compiler cannot build -fsanitize=address,undefined programs "
                    "(apt-get install -y clang libclang-rt-14-dev)")
    return cc


def test_sanitizer_driver_passes(tmp_path):
    """Kills: a contract violation of the generated API (status, untouched outputs, finite
    results, |u| <= umax, stage = its parts) or any ASan / UBSan report on the real
    sources; and a driver that stops covering a manifest function."""
    from maglev_sym.embedded.sanitize import run_sanitize

    _sanitizer_cc()
    res = run_sanitize(tmp_path, divzero=False)
    assert res.passed, res.stdout + res.stderr[-3000:]
    assert res.calls > 50000
    # the driver (compiled from the X-macro) covers every manifest function, in order
    every = api.function_names() + api.tick_function_names()
    assert res.covered == {"double": every, "float": every}


def _kernel_call(name):
    # the kernels with domain checks return their status (print_guarded_kernel)
    return re.compile(rf"^(\s*)(?:status = )?maglev_k_{name}\((x, ref, plant, [a-z_, ]*buf)\);$",
                      re.M)


#: (switch, function, injected statement after its kernel call, what the driver reports);
#: SWAP passes the simulated plant as the controller's model and the model as the plant
BUGS = [
    (1, "nested", "out[1] = buf[0];", "AddressSanitizer"),  # past the 1-element output
    (2, "nested", "out[0] = buf[0];", "output written on error"),  # before the status check
    (3, "stage_nested", "out[4] = buf[0];", "AddressSanitizer"),  # past the 4-element output
    (4, "stage_sliding", "out[3] = buf[3];", "output written on error"),  # a stage's last
    (5, "stage_nested", "SWAP", "plant_ctrl"),  # controller on the simulated plant
]
_SWITCH = """#include <stdlib.h>
static int maglev_injected_bug(void)
{
  const char *e = getenv("MAGLEV_INJECT");
  return (e != NULL) ? atoi(e) : 0;
}
"""


def _inject(src: str) -> str:
    """``src`` with every bug of :data:`BUGS` behind ``maglev_injected_bug() == k``."""
    for k, name, bug, _ in BUGS:
        call = _kernel_call(name)
        assert call.search(src), f"kernel call of maglev_{name} not found"
        if bug == "SWAP":
            def edit(m, k=k):
                return m.group(0).replace(
                    "plant, plant_ctrl,", f"(maglev_injected_bug() == {k}) ? plant_ctrl : plant, "
                    f"(maglev_injected_bug() == {k}) ? plant : plant_ctrl,")
        else:
            def edit(m, k=k, bug=bug):
                return f"{m.group(0)}\n{m.group(1)}if (maglev_injected_bug() == {k}) {{ {bug} }}"
        src = call.sub(edit, src, count=1)
    last = [m.end() for m in re.finditer(r"^#include .*$", src, re.M)][-1]
    return src[:last] + "\n" + _SWITCH + src[last:]


@pytest.fixture(scope="module")
def mutant_driver(tmp_path_factory):
    """The driver linked with the mutated double API (built once for the five bugs)."""
    from maglev_sym.embedded.sanitize import SANITIZE_FLAGS, build_driver

    cc = _sanitizer_cc()
    d = tmp_path_factory.mktemp("sanitize_mutant")
    g = d / "generated"
    shutil.copytree(generated_dir(), g)
    (g / "maglev.c").write_text(_inject((g / "maglev.c").read_text()))
    return build_driver(cc, d, SANITIZE_FLAGS, source_dir=g), cc


@pytest.mark.parametrize("k, name, bug, expect", [(0, "", "", None)] + BUGS,
                         ids=["none"] + [f"{n}: {b}" for _, n, b, _ in BUGS])
def test_sanitizer_driver_catches_injected_bugs(mutant_driver, k, name, bug, expect):
    """Each injected bug fails the driver with its report (none selected: it passes, so
    the switch itself breaks nothing).  Kills a driver without exact-size heap copies of
    the outputs (bugs 1, 3), without the untouched-outputs-on-error check of the single
    functions (2) and of every stage output (4), without the stage-versus-parts check on a
    controller model that differs from the plant (5)."""
    from maglev_sym.embedded.sanitize import run_driver

    exe, cc = mutant_driver
    res = run_driver(exe, cc, {"MAGLEV_INJECT": str(k)})
    if expect is None:
        assert res.passed, res.stdout + res.stderr[-3000:]
        return
    assert not res.passed
    assert expect in res.stderr + res.stdout


def _fuzz_cc(tmp_path):
    from maglev_sym.embedded.fuzz import fuzz_compiler

    cc = fuzz_compiler(tmp_path)
    if cc is None:
        pytest.skip("clang with libFuzzer not installed (apt-get install -y clang "
                    "libclang-rt-14-dev)")
    return cc


def test_fuzz_smoke(tmp_path):
    """Kills: a crash or sanitizer report under fuzzing (3 s: what it finds depends on the
    machine's speed, the seeds' coverage below does not), a replay that misses a function,
    variant or form."""
    from maglev_sym.embedded.fuzz import counted_names, run_fuzz

    _fuzz_cc(tmp_path)
    res = run_fuzz(3, tmp_path / "fz")
    assert res.passed, res.log_tail
    assert res.runs > 0
    # the replay (compiled from the X-macro) counts one entry per manifest function, variant
    # and form, in the manifest's order
    names = api.function_names()
    assert len(res.replay_names) == 4 * len(names) + 2 * len(api.tick_function_names())
    assert res.replay_names == counted_names()
    assert set(res.status_counts) == set(counted_names())


def test_fuzz_seeds_alone_reach_every_path(tmp_path):
    """The seed corpus, replayed without fuzzing, reaches the success path, the non-finite
    rejection and the NULL check of every function, variant and form (the fuzzer starts
    from all three on a loaded machine too).  Kills a seed set that leaves one of them to
    the mutations (the float tick-count NULL check was, and a loaded run missed it)."""
    from maglev_sym.embedded.fuzz import build_harnesses, counted_names, replay_counts, write_seeds

    _, replay = build_harnesses(_fuzz_cc(tmp_path))
    write_seeds(tmp_path)
    order, counts = replay_counts(replay, sorted(tmp_path.glob("seed*")))
    assert order == counted_names()
    for name, c in counts.items():
        assert len(c) == 8
        assert c[0] > 0, f"{name}: the success path is not reached"  # seeds are valid points
        assert c[1] > 0, f"{name}: no non-finite input rejected"  # the NaN seeds
        assert c[7] > 0, f"{name}: the NULL check is not reached"  # the NULL seeds


def test_fuzz_counts_follow_the_manifest(tmp_path):
    """Every manifest function, both variants and the batch forms, in the manifest's order;
    a manifest with a function removed changes the list (it is not typed anywhere)."""
    from maglev_sym.embedded.fuzz import counted_names

    man = json.loads((generated_dir() / "manifest.json").read_text())
    base = [f["name"].removeprefix(man["prefix"]) for f in man["functions"]]
    ticks = [f["name"].removeprefix(man["prefix"]) for f in man["tick_functions"]]
    names = counted_names()
    assert len(names) == 4 * len(base) + 2 * len(ticks)
    for i, n in enumerate(base):
        assert names[4 * i:4 * i + 4] == [f"maglev_{n}", f"maglev_{n}_batch", f"maglevf_{n}",
                                          f"maglevf_{n}_batch"]
    # then the tick-count time entry points, double and float (no batch form)
    assert names[4 * len(base):] == [p + n for n in ticks for p in ("maglev_", "maglevf_")]
    g = tmp_path / "g"
    shutil.copytree(generated_dir(), g)
    man["functions"] = man["functions"][1:]
    man["tick_functions"] = man["tick_functions"][1:]
    (g / "manifest.json").write_text(json.dumps(man))
    assert counted_names(g) == names[4:4 * len(base)] + names[4 * len(base) + 2:]
