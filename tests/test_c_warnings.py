"""Build hygiene of the generated C: every ``generated/*.c`` compiles warning-free with the
library's strict flags and with eight extra warnings.

The strict build is an -O2 object of the compile cache (``maglev_sym.embedded.compile_cache``):
the C-contract, simulator-fenv and PIL tests link the same objects, so each source is
compiled once per test run.  The eight extra warnings are front-end warnings (conversions,
shadowing, prototypes, promotion, float equality, qualifiers, undefined macros): a
syntax-only pass with them sees every one, and the warnings that need the optimiser (of
``-Wall -Wextra``) are in the strict -O2 build.  A control shows that the syntax-only pass
reports each of the eight.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from maglev_sym.embedded.compile_cache import CompileError, compile_object
from maglev_sym.runtime.build import STRICT_FLAGS, find_compiler

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
#: every generated C source (the double API maglev.c, the float API, the simulators, the
#: CasADi ABI, of every plant)
C_SOURCES = sorted(GENERATED.glob("*.c"))
EXTRA_WARNINGS = ["-Wconversion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes",
                  "-Wdouble-promotion", "-Wfloat-equal", "-Wcast-qual", "-Wundef"]
#: one snippet per extra warning that only that warning reports (the control)
TRIGGERS = {
    "-Wconversion": "int f(long a);\nint f(long a) { return a; }\n",
    "-Wshadow": "int f(int a);\nint f(int a) { int r = a; { int a = 2; r += a; } return r; }\n",
    "-Wstrict-prototypes": "int f();\nint f() { return 0; }\n",
    "-Wmissing-prototypes": "int f(void) { return 0; }\n",
    "-Wdouble-promotion": "double f(float a);\ndouble f(float a) { return a * 2.0; }\n",
    "-Wfloat-equal": "int f(double a);\nint f(double a) { return a == 1.5; }\n",
    "-Wcast-qual": "char *f(const char *a);\nchar *f(const char *a) { return (char *)a; }\n",
    "-Wundef": "#if MAGLEV_NOT_DEFINED_ANYWHERE\n#endif\nint f(void);\n",
}


def _syntax_only(src: Path, flags: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([find_compiler(), *flags, "-fsyntax-only", f"-I{GENERATED}", str(src)],
                          capture_output=True, text=True)


def test_generated_c_compiles_warning_free_with_strict_flags():
    """Kills: any warning of gcc at -O2 with -std=c99 -pedantic -Wall -Wextra in any
    generated source (the library's build flags, maglev_sym.runtime.build.STRICT_FLAGS)."""
    assert STRICT_FLAGS == ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
    assert GENERATED / "maglev.c" in C_SOURCES
    for src in C_SOURCES:
        try:
            built = compile_object(find_compiler(), src, [*STRICT_FLAGS, f"-I{GENERATED}"])
        except CompileError as exc:
            pytest.fail(f"{src.name}:\n{exc}")
        assert built.stderr == "", f"{src.name}:\n{built.stderr}"


def test_generated_c_compiles_warning_free_with_extra_warnings():
    """Measured clean with gcc 12 for all of EXTRA_WARNINGS; a regression fails here
    and lists the warnings."""
    import re

    for src in C_SOURCES:
        res = _syntax_only(src, STRICT_FLAGS + EXTRA_WARNINGS)
        warnings = sorted(set(re.findall(r"\[(-W[\w=-]+)\]", res.stderr)))
        assert res.returncode == 0 and res.stderr == "", \
            f"{src.name}: warnings {warnings}:\n{res.stderr}"


@pytest.mark.parametrize("flag", EXTRA_WARNINGS)
def test_syntax_only_pass_reports_each_extra_warning(tmp_path, flag):
    """Control: the syntax-only pass reports each of the eight (and the snippet is clean
    without it), so the test above can fail for every flag it lists."""
    src = tmp_path / "w.c"
    src.write_text(TRIGGERS[flag])
    assert _syntax_only(src, STRICT_FLAGS).returncode == 0
    bad = _syntax_only(src, STRICT_FLAGS + [flag])
    assert bad.returncode != 0 and f"[-Werror={flag[2:]}]" in bad.stderr, bad.stderr
