"""The build cache (issue 15 item 3) and the lookup of generated C and prebuilt libraries
(issue 14 item 1): safe across threads and processes, self-repairing, usable when the cache
folder cannot be written, and a prebuilt library used only for the sources it was built from.

Each test uses its own cache folder (``$MAGLEV_SYM_BUILD_DIR``) and a counting compiler
(``$CC``: a script that logs each call, then runs the real compiler), and builds the float
library (the cheapest to compile).  A library path is never loaded before it is damaged
(the loader would reuse the loaded copy).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import cache_helpers
import numpy as np
import pytest

from maglev_sym.runtime import resources
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.build import (
    CompilerNotFoundError,
    build_library,
    cache_dir,
    default_generated_dir,
    prebuild_libraries,
)

REPO = Path(__file__).resolve().parent.parent
ELF = b"\x7fELF"


@pytest.fixture
def counting_cc(tmp_path, monkeypatch):
    """``$CC`` logging one line per compiler call; the cache in a fresh folder
    (:func:`cache_helpers.counting_cc`): the number of compilations so far."""
    return cache_helpers.counting_cc(tmp_path, monkeypatch)


def _leftovers(d: Path) -> list[str]:
    """Files of ``d`` that are neither the lock, a library nor a library's record."""
    return sorted(p.name for p in d.iterdir()
                  if p.name != ".lock" and not p.name.endswith((".so", ".so.json")))


def test_four_threads_into_an_empty_cache_compile_once(counting_cc, tmp_path):
    """Kills: a temporary named per process only and no lock (issue 15.3: FileNotFoundError in
    1-2 of 4 threads), and a missing lock (each thread compiles: 4 calls, not 1)."""
    start = threading.Barrier(4)
    results, errors = [], []

    def work():
        start.wait()
        try:
            results.append(build_library(precision="float"))
        except Exception as err:  # noqa: BLE001 - reported below
            errors.append(err)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(set(results)) == 1 and results[0].parent == tmp_path / "cache"
    assert results[0].read_bytes()[:4] == ELF
    assert counting_cc() == 1
    assert _leftovers(tmp_path / "cache") == []  # no temporary left behind


_PROCESS = """
import sys, time
from pathlib import Path
from maglev_sym.runtime.build import build_library
go = Path(sys.argv[1])
(go.parent / ("ready" + sys.argv[2])).touch()
while not go.exists():
    time.sleep(0.01)
print(build_library(precision="float"))
"""


def test_two_processes_into_an_empty_cache_compile_once(counting_cc, tmp_path):
    """Kills: a lock among threads only (no ``flock``): both processes, released together,
    compile (2 calls, not 1)."""
    go = tmp_path / "go"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    procs = [subprocess.Popen([sys.executable, "-c", _PROCESS, str(go), str(i)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(2)]
    deadline = time.monotonic() + 120
    while not all((tmp_path / f"ready{i}").exists() for i in range(2)):
        assert time.monotonic() < deadline and all(p.poll() is None for p in procs)
        time.sleep(0.02)
    go.touch()
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    paths = {o[0].strip() for o in outs}
    assert len(paths) == 1 and Path(paths.pop()).read_bytes()[:4] == ELF
    assert counting_cc() == 1


@pytest.mark.parametrize("damage", [b"", b"not a shared library\n" * 50],
                         ids=["zero-byte", "overwritten"])
def test_a_damaged_cached_library_is_rebuilt(counting_cc, damage):
    """Kills: trusting any existing file (the zero-byte library of issue 15.3 is never
    rebuilt) and checking only the size (an overwritten, non-empty file is kept)."""
    path = build_library(precision="float")
    good = path.read_bytes()
    tmp = path.with_name("damaged")
    tmp.write_bytes(damage)
    os.replace(tmp, path)
    again = build_library(precision="float")
    assert again == path and path.read_bytes() == good
    assert counting_cc() == 2


def test_a_library_the_loader_refuses_is_rebuilt_once(counting_cc):
    """Kills: ``load_library`` without the rebuild on ``OSError``.  The file has an ELF header
    but no content and a record that matches it (as if the compiler had written it), so it
    passes the cache's checks and dlopen refuses it."""
    path = build_library(precision="float")
    tmp = path.with_name("truncated")
    tmp.write_bytes(ELF + bytes(4096))
    os.replace(tmp, path)
    record = path.with_name(path.name + ".json")
    rec = json.loads(record.read_text())
    rec.update(sha256=hashlib.sha256(path.read_bytes()).hexdigest(), size=path.stat().st_size)
    record.write_text(json.dumps(rec))
    lib = load_library(precision="float")
    assert lib.path == path and counting_cc() == 2
    d = lib.call("ref_sine", [0.25], [0.1, 0.2, 2.0])  # x1* = c + a sin(w t) and derivatives
    w, t = 2.0, 0.25
    want = [0.1 + 0.2 * np.sin(w * t), 0.2 * w * np.cos(w * t), -0.2 * w**2 * np.sin(w * t),
            -0.2 * w**3 * np.cos(w * t)]
    np.testing.assert_allclose(d, want, rtol=1e-6)


def test_an_unwritable_cache_warns_once_and_builds_in_a_temporary_folder(counting_cc, tmp_path,
                                                                       monkeypatch):
    """Kills: no fallback (the traceback of issue 15.3), a warning on every call, and a
    warning that does not name the folder."""
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    bad = blocker / "cache"  # cannot be created: its parent is a file
    monkeypatch.setenv("MAGLEV_SYM_BUILD_DIR", str(bad))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = build_library(precision="float")
        folder = cache_dir()
    msgs = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(msgs) == 1 and str(bad) in msgs[0] and str(folder) in msgs[0]
    assert path.parent == folder and not str(folder).startswith(str(tmp_path))
    assert path.read_bytes()[:4] == ELF and counting_cc() == 1
    shutil.rmtree(folder)


_copy_sources = cache_helpers.copy_sources  # the float library's generated files


def test_a_prebuilt_library_is_used_only_for_its_own_sources(counting_cc, tmp_path,
                                                             monkeypatch):
    """Kills: a loader that trusts any prebuilt library (no source hash check), and a hash
    that leaves out the headers.  With no compiler on PATH a rejected prebuilt library
    ends in CompilerNotFoundError, so the test sees which library was used."""
    g = _copy_sources(tmp_path / "generated")
    lib_dir = tmp_path / "prebuilt"
    index = prebuild_libraries(g, lib_dir, precisions=("float",))
    assert list(index["libraries"]) == ["maglev_f32"] and counting_cc() == 1
    monkeypatch.setattr(resources, "prebuilt_dir", lambda: lib_dir)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    path = build_library(g, precision="float")
    assert path.parent == lib_dir and path.read_bytes()[:4] == ELF
    for name, edit in (("maglev_f32.h", "/* header edited */\n"),
                       ("maglev_f32.c", "/* source edited */\n")):
        original = (g / name).read_bytes()
        (g / name).write_bytes(original + edit.encode())
        with pytest.raises(CompilerNotFoundError, match="no prebuilt library matches"):
            build_library(g, precision="float")
        (g / name).write_bytes(original)
    assert build_library(g, precision="float") == path


def test_generated_dir_lookup_order(tmp_path, monkeypatch):
    """Kills: ignoring $MAGLEV_SYM_GENERATED, and preferring the packaged copy (or nothing)
    over the checkout's generated/ in a source checkout."""
    monkeypatch.setenv("MAGLEV_SYM_GENERATED", str(tmp_path))
    assert default_generated_dir() == tmp_path
    monkeypatch.delenv("MAGLEV_SYM_GENERATED")
    assert default_generated_dir() == REPO / "generated"


def test_default_cache_folder(tmp_path, monkeypatch):
    """Kills: ignoring $MAGLEV_SYM_BUILD_DIR, and a default outside the user cache folder
    (XDG_CACHE_HOME on Linux)."""
    monkeypatch.setenv("MAGLEV_SYM_BUILD_DIR", str(tmp_path / "b"))
    assert resources.default_cache_dir() == tmp_path / "b"
    monkeypatch.delenv("MAGLEV_SYM_BUILD_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert resources.default_cache_dir() == tmp_path / "xdg" / "maglev_sym"


def test_bad_precision_is_refused():
    """Kills: an unknown precision silently building the double library."""
    with pytest.raises(ValueError, match="precision"):
        build_library(precision="half")
    with pytest.raises(ValueError, match="precisions|precision"):
        prebuild_libraries(default_generated_dir(), Path("unused"), precisions=("half",))
