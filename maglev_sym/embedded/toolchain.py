"""Tools, flags and folders shared by the embedded checks.

Every external program is looked up on ``PATH``; a missing one raises
:class:`ToolMissingError` naming the Debian package that provides it (``make
embedded-tools`` installs them all).  Compiles have no wall-clock timeout (a loaded
machine is slow, not wrong; builds go through :mod:`.compile_cache`); the programs the
checks run (the sanitizer driver, the fuzzer, QEMU) are bounded by their work (call
counts, ``-max_total_time``, the firmware's finite program) and get :data:`RUN_LIMIT`, a
wall-clock limit far above their idle time, only so that a hung process cannot stall CI.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..codegen.targets import TARGETS
from ..runtime.build import default_generated_dir

__all__ = ["EMBEDDED_DIR", "generated_dir", "REPO", "STRICT", "FLOAT_STRICT", "TARGETS",
           "ToolMissingError", "tool", "have", "run", "build_dir", "PACKAGES", "newlib_installed",
           "RUN_LIMIT"]

EMBEDDED_DIR = Path(__file__).resolve().parent
PACKAGE_DIR = EMBEDDED_DIR.parent
REPO = PACKAGE_DIR.parent


def generated_dir() -> Path:
    """``generated/`` of the checkout, or ``$MAGLEV_SYM_GENERATED`` (read at each call)."""
    return default_generated_dir()

#: the project's strict C flags (maglev_sym.runtime.build.STRICT_FLAGS without -O2)
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
#: the single-precision proof: any implicit float -> double promotion or narrowing fails
FLOAT_STRICT = STRICT + ["-Wdouble-promotion", "-Wfloat-conversion"]

#: wall-clock limit (s) of a program run by a check: over 100 times the idle time of the
#: longest one (the PIL firmware on QEMU, about 10 s), so only a hung process reaches it
RUN_LIMIT = 1800.0

#: program -> Debian package
PACKAGES = {
    "arm-none-eabi-gcc": "gcc-arm-none-eabi", "arm-none-eabi-nm": "binutils-arm-none-eabi",
    "arm-none-eabi-size": "binutils-arm-none-eabi",
    "arm-none-eabi-objdump": "binutils-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm", "cppcheck": "cppcheck", "clang": "clang",
    "clang-tidy": "clang-tidy", "gcc": "gcc",
}


class ToolMissingError(RuntimeError):
    """A required program is not installed."""


def have(name: str) -> bool:
    return shutil.which(name) is not None


def tool(name: str, *alternatives: str) -> str:
    """Absolute path of the first of ``name, *alternatives`` on PATH, else raise."""
    for cand in (name, *alternatives):
        path = shutil.which(cand)
        if path:
            return path
    pkg = PACKAGES.get(name, name)
    raise ToolMissingError(f"{name} not found: install it with `apt-get install -y {pkg}` "
                           "(or `make embedded-tools`)")


def newlib_installed() -> bool:
    """arm-none-eabi-gcc can find newlib's math.h (package libnewlib-arm-none-eabi)."""
    if not have("arm-none-eabi-gcc"):
        return False
    p = subprocess.run(["arm-none-eabi-gcc", "-print-file-name=libm.a"], capture_output=True,
                       text=True)
    return p.returncode == 0 and os.path.isabs(p.stdout.strip())


def run(cmd: list[str], timeout: float | None = None, cwd: Path | None = None,
        check: bool = True, env: dict | None = None, input: str | None = None
        ) -> subprocess.CompletedProcess:
    """Run ``cmd`` (no timeout unless one is given); on failure (if ``check``) raise with its
    output."""
    try:
        p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                           timeout=timeout, cwd=cwd, env=env, input=input)
    except subprocess.TimeoutExpired as exc:
        raise RuntimeError(f"timed out after {timeout} s: {' '.join(map(str, cmd))}") from exc
    if check and p.returncode != 0:
        raise RuntimeError(f"command failed ({p.returncode}): {' '.join(map(str, cmd))}\n"
                           f"{p.stdout[-4000:]}\n{p.stderr[-4000:]}")
    return p


def build_dir(name: str, base: Path | None = None) -> Path:
    """A fresh folder for build artifacts: ``base/name`` or a new temporary folder."""
    if base is None:
        return Path(tempfile.mkdtemp(prefix=f"maglev_{name}_"))
    d = Path(base) / name
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    return d
