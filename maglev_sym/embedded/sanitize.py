"""Sanitizers: the C test driver ``sanitize_driver.c`` under ASan + UBSan.

The driver (not ctypes) calls every generated function of both variants (the
header's X-macro ``MAGLEV_FOR_EACH_FUNCTION``) on valid inputs
(``MAGLEV_DEFAULT_<kind>``) and on every error path (the cases of :mod:`.cases`,
written from the declarations), with exact-size heap copies of each argument; it is
compiled with ``-fsanitize=address,undefined -fno-sanitize-recover=all`` (with clang
if available, else gcc), so the first sanitizer report aborts the run with a nonzero
status.  Each translation unit is an object of :mod:`.compile_cache`, compiled once per
flag set: the driver and the float API are shared by every build that links them (a
mutated double API, the fuzzer's replay).

A second, informational build adds ``-fsanitize=float-divide-by-zero`` (not part
of ``undefined``: IEEE 754 defines x/0); its sites are listed in the report.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from . import api
from .cases import write_cases_header
from .compile_cache import CompileError, compile_object, link
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, RUN_LIMIT, build_dir, run

__all__ = ["SANITIZE_FLAGS", "SanitizeResult", "sanitizer_compiler", "run_sanitize",
           "build_driver", "run_driver", "SANITIZE_ENV"]

SANITIZE_FLAGS = ["-g", "-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                  "-fno-sanitize-recover=all"]
DIVZERO_FLAGS = ["-g", "-O1", "-fsanitize=float-divide-by-zero"]


@cache
def _works(cc: str, flags: tuple[str, ...]) -> bool:
    """``cc`` builds and runs a program with ``flags`` (once per process)."""
    with tempfile.TemporaryDirectory(prefix="maglev_sanprobe_") as work:
        src = Path(work) / "probe.c"
        src.write_text("int main(void) { return 0; }\n")
        try:
            exe = link(cc, [compile_object(cc, src, flags)], flags, "probe").path
        except CompileError:
            return False
        return subprocess.run([str(exe)], capture_output=True).returncode == 0


def sanitizer_compiler(out: Path | None = None) -> str | None:
    """The first of clang, gcc, cc that builds and runs an ASan+UBSan program, or None
    (``out`` is not used any more: the probe goes through the compile cache)."""
    for cc in ("clang", "clang-14", "gcc", "cc"):
        path = shutil.which(cc)
        if path and _works(path, tuple(SANITIZE_FLAGS)):
            return path
    return None


@dataclass
class SanitizeResult:
    compiler: str
    returncode: int
    stdout: str
    stderr: str
    calls: int
    contract_failures: int
    divzero_sites: dict = field(default_factory=dict)  # file -> function -> lines (informational)
    covered: dict = field(default_factory=dict)  # precision -> functions, in the driver's order

    @property
    def passed(self) -> bool:
        return (self.returncode == 0 and self.contract_failures == 0
                and "runtime error" not in self.stderr and "AddressSanitizer" not in self.stderr)


def build_driver(cc: str, out: Path, flags: list[str], source_dir: Path | None = None,
                 name: str = "sanitize_driver") -> Path:
    """The driver linked from three cached objects: ``sanitize_driver.c`` (with the cases
    header written into ``out``), the double and the float API, each compiled once per
    flag set (and source) per cache."""
    src = api.sources(source_dir)
    g = src["double"].parent
    write_cases_header(out / "harness_cases.h")
    lib_flags = [*FLOAT_STRICT, *flags, f"-I{g}"]
    objs = [compile_object(cc, EMBEDDED_DIR / "sanitize_driver.c",
                           [*lib_flags, f"-I{out}", f"-I{EMBEDDED_DIR}"]),
            compile_object(cc, src["double"], lib_flags),
            compile_object(cc, src["float"], lib_flags)]
    return link(cc, objs, flags, name).path


#: the driver's environment: the first sanitizer report ends the run
SANITIZE_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:halt_on_error=1",
                "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", "PATH": "/usr/bin:/bin"}


def run_driver(exe: Path, cc: str, extra_env: dict | None = None) -> SanitizeResult:
    """Run a built driver (its work is bounded: a fixed list of calls) and parse its output."""
    p = run([exe], timeout=RUN_LIMIT, check=False, env={**SANITIZE_ENV, **(extra_env or {})})
    m = re.search(r"(\d+) calls, (\d+) contract failures", p.stdout)
    calls, fails = (int(m.group(1)), int(m.group(2))) if m else (0, -1)
    res = SanitizeResult(Path(cc).name, p.returncode, p.stdout, p.stderr, calls, fails)
    for ln in p.stdout.splitlines():
        mm = re.match(r"covered (\w+) (\w+)$", ln)
        if mm:
            res.covered.setdefault(mm.group(1), []).append(mm.group(2))
    return res


def run_sanitize(base: Path | None = None, source_dir: Path | None = None,
                 divzero: bool = True) -> SanitizeResult:
    """Build and run the driver; raise RuntimeError if no compiler supports sanitizers."""
    out = build_dir("sanitize", base)
    cc = sanitizer_compiler()
    if cc is None:
        raise RuntimeError("no host compiler builds -fsanitize=address,undefined programs "
                           "(install clang and libclang-rt-14-dev, or gcc with libasan/libubsan)")
    res = run_driver(build_driver(cc, out, SANITIZE_FLAGS, source_dir), cc)
    if divzero and "clang" in Path(cc).name:
        exe2 = build_driver(cc, out, DIVZERO_FLAGS, source_dir, "sanitize_driver_divzero")
        p2 = run([exe2], timeout=RUN_LIMIT, check=False,
                 env={"UBSAN_OPTIONS": "halt_on_error=0", "PATH": "/usr/bin:/bin"})
        for ln in p2.stderr.splitlines():
            mm = re.match(r"(.+?):(\d+):\d+: runtime error: division by zero", ln)
            if mm:
                fname, line = Path(mm.group(1)).name, int(mm.group(2))
                fn = function_at(api.sources(source_dir)["double"].parent / fname, line)
                res.divzero_sites.setdefault(fname, {}).setdefault(fn, []).append(line)
    return res


def function_at(path: Path, line: int) -> str:
    """Name of the C function whose body contains ``line`` (1-based) of ``path``."""
    name = "?"
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return name
    for i, text in enumerate(lines[:line], start=1):
        m = re.match(r"^(?:static )?(?:void|int|long) (\w+)\(", text)
        if m and i <= line:
            name = m.group(1)
    return name
