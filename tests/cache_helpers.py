"""Helpers of the build-cache security tests (tests/test_cache_security.py,
tests/test_library_integrity.py): a counting compiler, real foreign libraries, a loader run
in a child process.

Each test gets its own cache folder (``$MAGLEV_SYM_BUILD_DIR``, created by the cache itself)
and builds the float library, the cheapest to compile.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

from maglev_sym.runtime.build import default_generated_dir

REPO = Path(__file__).resolve().parent.parent
ELF = b"\x7fELF"
#: a uid other than ours (``nobody``): the owner of a planted file
OTHER_UID = 65534


def counting_cc(tmp_path: Path, monkeypatch):
    """Set ``$CC`` to a script logging one line per compiler call and the cache to
    ``tmp_path/cache``; return a function giving the number of compilations so far."""
    real = shutil.which(os.environ.get("CC") or "cc") or shutil.which("gcc")
    assert real, "the cache tests need a C compiler"
    log = tmp_path / "cc.log"
    script = tmp_path / "countcc"
    script.write_text(f'#!/bin/sh\necho "$*" >> "{log}"\nexec "{real}" "$@"\n')
    script.chmod(0o755)
    monkeypatch.setenv("CC", str(script))
    monkeypatch.setenv("MAGLEV_SYM_BUILD_DIR", str(tmp_path / "cache"))
    return lambda: sum("--version" not in line
                       for line in (log.read_text().splitlines() if log.exists() else []))


def real_cc() -> str:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "the cache tests need a C compiler"
    return cc


def planted_library(dest: Path, marker: Path) -> Path:
    """A valid shared library whose constructor creates ``marker`` (code that runs at dlopen)."""
    src = dest.with_suffix(".c")
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void planted(void)'
                   f' {{ FILE *f = fopen("{marker}", "w"); if (f) fclose(f); }}\n')
    subprocess.run([real_cc(), "-shared", "-fPIC", str(src), "-o", str(dest)], check=True)
    return dest


def host_libm() -> Path | None:
    """The path of the C math library this process has mapped (a valid ELF, not ours)."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return None
    for line in maps.splitlines():
        path = line.split()[-1]
        if "/libm.so" in path or "/libm-" in path:
            return Path(path)
    return None


_LOAD = """
import sys
from maglev_sym.runtime.bindings import load_library
lib = load_library(precision="float")
print(lib.path)
print(*lib.call("ref_sine", [0.25], [0.1, 0.2, 2.0]).tolist())
"""


def load_in_child() -> subprocess.CompletedProcess:
    """Load the float library in a fresh process (nothing memoised; a crash stays there)
    and evaluate the sine reference at t = 0.25 s."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-c", _LOAD], env=env, capture_output=True,
                          text=True, timeout=600)


def sine_reference() -> list[float]:
    """x1* = c + a sin(w t) and its derivatives at t = 0.25 s, c, a, w = 0.1, 0.2, 2."""
    w, t, a = 2.0, 0.25, 0.2
    return [0.1 + a * math.sin(w * t), a * w * math.cos(w * t), -a * w**2 * math.sin(w * t),
            -a * w**3 * math.cos(w * t)]


def copy_sources(dest: Path) -> Path:
    """A copy of the float library's generated files (sources, headers, manifest)."""
    g = default_generated_dir()
    dest.mkdir()
    for name in ("manifest.json", "maglev_f32.c", "maglev.h", "maglev_f32.h", "maglev_sim.h",
                 "maglev_fw_f32.c", "maglev_fw_f32.h"):
        shutil.copy2(g / name, dest / name)
    return dest


def leftovers(d: Path) -> list[str]:
    """Files of cache folder ``d`` that are neither the lock, a library nor its record."""
    return sorted(p.name for p in d.iterdir()
                  if p.name != ".lock" and not p.name.endswith((".so", ".so.json")))
