"""MISRA C:2012 rules 10.3 (on ``return``) and 5.1, which cppcheck's addon does not check
here (issue 25 item 5): the scan itself, the generated API's compliance, and the
toolchain evidence behind the 5.1 deviation.

Mutants killed: the validators' ``? 1 : 0`` dropped from the generator
(``spec/vectors.py``: every plant's API again returns Booleans as int); a scan that
misses a Boolean return or flags an arithmetic one (``>>``, ``->``, a conditional);
a single-point entry point whose name is not distinct in 31 characters (the deviations
cover only the batch forms and two verbs of one controller's firmware API); a toolchain
that truncates external identifiers.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from maglev_sym.embedded import misra_scan
from maglev_sym.embedded.api import plant_api_sources

C_CASES = {
    "int f(int a, int b)\n{\n  return a && b;\n}\n": 1,
    "int f(int a)\n{\n  return (a > 0);\n}\n": 1,
    "static int f(const double *v)\n{\n  return (v[0] >= 1.0) &&\n         (v[1] <= 2.0);\n}\n": 1,
    "int f(int a)\n{\n  return !a;\n}\n": 1,
    "int f(int a, int b)\n{\n  return (a == b) ? 1 : 0;\n}\n": 0,
    "int f(int a)\n{\n  return ((a > 0) && (a < 9)) ? 1 : 0;\n}\n": 0,
    "int f(int a)\n{\n  return a >> 2;\n}\n": 0,
    "int f(const struct s *p)\n{\n  return p->n;\n}\n": 0,
    "int f(int a)\n{\n  return (a < 0) ? -1 : a;\n}\n": 0,
    "int f(int n)\n{\n  return n;\n}\n": 0,
    "double f(double a)\n{\n  return a;\n}\n": 0,
}


@pytest.mark.parametrize("code,expected", list(C_CASES.items()))
def test_the_scan_flags_exactly_the_boolean_returns(tmp_path, code, expected):
    src = tmp_path / "x.c"
    src.write_text(code)
    assert len(misra_scan.boolean_returns(src)) == expected


@pytest.mark.parametrize("src", plant_api_sources(), ids=lambda p: p.name)
def test_no_generated_function_returns_a_boolean_as_int(src):
    """Every plant's API, double and float (ball_f32.c too): rule 10.3 on return."""
    assert misra_scan.boolean_returns(src) == []


#: the verbs of a controller's firmware API (generated/<stem>_fw.h, docs/FIRMWARE_STEP.md)
FW_VERBS = ("init", "step", "reset", "state", "ctx_size")


def _fw_entry(name: str):
    """``(<prefix><controller>, verb)`` of a firmware entry point of a registered
    controller and plant, else None."""
    from maglev_sym.controllers import controllers
    from maglev_sym.plants import plants

    apis = {pre + c.name for pl in plants().values() for pre in (pl.prefix, pl.float_prefix)
            for c in controllers().values()}
    for verb in FW_VERBS:
        if name.endswith("_" + verb) and name[:-len(verb) - 1] in apis:
            return name[:-len(verb) - 1], verb
    return None


def test_the_5_1_deviations_cover_only_their_constructs():
    """The premises of the two 5.1 deviations in static_deviations.json: every identifier
    not distinct in 31 characters is ``<name>_batch`` next to ``<name>`` (the checked API's
    headers), or two verbs of one controller's firmware API (``<p><C>_state`` beside
    ``<p><C>_step``, in a ``_fw`` header); the single-point entry points are distinct among
    themselves.  Kills: a renamed entry point that collides with another function, a
    deviation widened to any pair."""
    headers = [s.with_suffix(".h") for s in plant_api_sources()]
    found = misra_scan.indistinct_externals(headers)
    assert found, "no pair left: drop the deviation (the scan would report it stale)"
    for header, _, name, other in found:
        if "_fw" in header:
            a, b = _fw_entry(name), _fw_entry(other)
            assert a and b and a[0] == b[0] and a[1] != b[1], (header, name, other)
        else:
            assert name == other + "_batch" or other == name + "_batch", (name, other)
    assert any("_fw" not in h for h, *_ in found)


TOOLCHAINS = {
    "gcc": ["gcc"],
    "clang": ["clang"],
    "arm-none-eabi-gcc": ["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-nostdlib",
                          "-Wl,--entry=main"],
}
LONG = "maglev_identifier_of_thirty_one_"  # 32 characters: the names differ after it


@pytest.mark.parametrize("toolchain", sorted(TOOLCHAINS))
def test_each_toolchain_keeps_identifiers_distinct_beyond_31_characters(tmp_path, toolchain):
    """The evidence of the 5.1 deviation: two external functions equal in their first 31
    (here 32) characters, defined in two translation units and linked, are two symbols,
    and (on the host) each call reaches its own function."""
    cmd = TOOLCHAINS[toolchain]
    if shutil.which(cmd[0]) is None:
        pytest.fail(f"{cmd[0]} is not installed (make embedded-tools)")
    (tmp_path / "a.c").write_text(f"int {LONG}a(void);\nint {LONG}a(void) {{ return 1; }}\n")
    (tmp_path / "b.c").write_text(f"int {LONG}b(void);\nint {LONG}b(void) {{ return 2; }}\n")
    (tmp_path / "main.c").write_text(
        f"int {LONG}a(void);\nint {LONG}b(void);\n"
        f"int main(void) {{ return {LONG}a() * 10 + {LONG}b(); }}\n")
    exe = tmp_path / "x"
    p = subprocess.run([*cmd, "-std=c99", "-O0", *(str(tmp_path / f) for f in
                                                   ("a.c", "b.c", "main.c")), "-o", str(exe)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    nm = shutil.which("arm-none-eabi-nm" if toolchain.startswith("arm") else "nm")
    syms = subprocess.run([nm, str(exe)], capture_output=True, text=True).stdout
    addr = {ln.split()[-1]: ln.split()[0] for ln in syms.splitlines() if LONG in ln}
    assert set(addr) == {LONG + "a", LONG + "b"} and len(set(addr.values())) == 2, syms
    if not toolchain.startswith("arm"):
        assert subprocess.run([str(exe)]).returncode == 12


def test_the_static_analysis_runs_the_scan_on_every_plant():
    from maglev_sym.embedded.static_analysis import ANALYSERS, analysed_sources

    assert misra_scan.TOOL in ANALYSERS
    names = {p.name for p in analysed_sources()}
    assert {"maglev.c", "maglev_f32.c", "ball.c", "ball_f32.c"} <= names
    assert not any("_sim" in n or "casadi" in n for n in names)
    assert Path(analysed_sources()[0]).name == "maglev.c"


def test_the_matrix_states_each_rule_from_the_findings():
    """Every guideline once (17 directives, 158 rules); a rule with only accepted findings
    is a deviation quoting its reason, one with an unaccepted finding 'not accepted', a
    checked rule without findings compliant, an unchecked one 'not checked by a tool'.
    Kills a status read from the wrong finding or a rule dropped from the list."""
    from maglev_sym.embedded.misra_matrix import DIRECTIVES, RULES, matrix
    from maglev_sym.embedded.static_analysis import AnalysisResult, Finding
    from maglev_sym.embedded.static_deviations import Deviation

    dev = Deviation("cppcheck", "misra-c2012-8.7", "the entry points", "x",
                    "because a library's entry points are called from other files")
    ok = Finding("cppcheck", "misra-c2012-8.7", "maglev.c", 1, "m", deviation=dev)
    bad = Finding("cppcheck", "misra-c2012-2.5", "maglev.c", 2, "m")
    rows = {r["id"]: r for r in matrix(AnalysisResult(findings=[ok, bad]))}
    assert len(rows) == len(RULES) + len(DIRECTIVES) == 175
    assert rows["Rule 8.7"]["status"] == "deviation" and "because" in rows["Rule 8.7"]["notes"]
    assert rows["Rule 2.5"]["status"] == "not accepted"
    assert rows["Rule 10.3"]["status"] == "compliant" and "scan" in rows["Rule 10.3"]["checked_by"]
    assert rows["Rule 12.5"]["status"] == "not checked by a tool"
    assert rows["Dir 4.1"]["status"] == "not checked by a tool"
