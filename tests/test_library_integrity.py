"""A library is loaded only if it is the one built from the sources in use (issue 26,
security): each cached library has a record of its own SHA-256 and of its sources', checked
before ``dlopen``; a truncated, foreign or unrecorded library is rebuilt, never loaded; the
wheel's index is refused with one line when it is malformed or names a file that is not
the library it records.

Damage is real: a truncation of a real library (``os.truncate``: a valid ELF header with
segments past the end, which crashed every run with SIGBUS), a valid library compiled from
other sources, the host's libm.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import pytest
from cache_helpers import (
    copy_sources,
    counting_cc,
    host_libm,
    leftovers,
    load_in_child,
    sine_reference,
)

from maglev_sym.runtime import resources
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.build import CompilerNotFoundError, build_library, prebuild_libraries

pytestmark = pytest.mark.slow  # compiles and runs harnesses: scheduled first


@pytest.fixture
def cc(tmp_path, monkeypatch):
    return counting_cc(tmp_path, monkeypatch)


def _record(path: Path) -> dict:
    return json.loads(path.with_name(path.name + ".json").read_text())


@pytest.mark.parametrize("keep", [1024, 0.5, -8192], ids=["1KB", "half", "all-but-8KB"])
def test_a_truncated_library_is_rebuilt_not_loaded(cc, keep):
    """Kills: a header-only check (a really truncated library, header intact, is mapped by
    dlopen and crashes the process with SIGBUS on every run; the loader's OSError retry
    never sees it) and a size check alone.  A fresh process loads, as the next run would."""
    path = build_library(precision="float")
    good = path.read_bytes()
    size = int(keep * len(good)) if isinstance(keep, float) else keep % len(good)
    os.truncate(path, size)
    proc = load_in_child()
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    out = proc.stdout.splitlines()
    assert out[0] == str(path) and path.read_bytes() == good and cc() == 2
    assert [float(v) for v in out[1].split()] == pytest.approx(sine_reference(), rel=1e-6)


def _foreign_library(tmp_path: Path) -> Path:
    """A valid float library compiled from other sources (one constant of the source
    edited), built through the cache under its own name; returns its path."""
    g = copy_sources(tmp_path / "other")
    src = g / "maglev_f32.c"
    text = src.read_text()
    assert "0.5f" in text
    src.write_text(text.replace("0.5f", "0.25f", 1))
    return build_library(g, precision="float")


@pytest.mark.parametrize("with_record", [False, True], ids=["library", "library+record"])
def test_a_valid_library_from_other_sources_is_rebuilt(cc, tmp_path, with_record):
    """Kills: trusting the name (a valid library compiled from other sources, copied under
    the cache name, gives other trajectories silently), a record without the sources'
    hash (copying the foreign library's record along makes its hash check pass) and
    a memoised path that is not checked again (the first call of this process memoised
    the good library)."""
    path = build_library(precision="float")
    good = path.read_bytes()
    foreign = _foreign_library(tmp_path)
    assert foreign != path and foreign.read_bytes() != good and cc() == 2
    shutil.copy(foreign, path)
    record = foreign.with_name(foreign.name + ".json")
    if with_record and record.exists():
        shutil.copy(record, path.with_name(path.name + ".json"))
    assert build_library(precision="float") == path
    assert path.read_bytes() == good and cc() == 3


def test_a_valid_elf_that_is_not_the_library_is_rebuilt(cc):
    """Kills: an ELF-header check (the host's libm under the cache name passes it and every
    load ends in an AttributeError traceback)."""
    libm = host_libm()
    if libm is None:
        pytest.skip("no /proc/self/maps to find the host's libm")
    path = build_library(precision="float")
    good = path.read_bytes()
    shutil.copy(libm, path)
    lib = load_library(precision="float")
    assert lib.path == path and path.read_bytes() == good and cc() == 2
    assert lib.call("ref_sine", [0.25], [0.1, 0.2, 2.0]).tolist() == pytest.approx(
        sine_reference(), rel=1e-6)


def test_each_library_has_a_record_of_itself_and_its_sources(cc):
    """Kills: no record, a record of another file's hash, a record that leaves out the
    sources or the flags, and a record written in place (a temporary left behind).  A
    library without a record (a cache of an earlier version) is rebuilt once by the next
    process, then kept."""
    path = build_library(precision="float")
    rec = _record(path)
    assert rec["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert rec["size"] == path.stat().st_size and rec["library"] == path.name
    assert len(rec["sources_sha256"]) == 64 and "-shared" in rec["flags"]
    assert rec["compiler"] == os.environ["CC"] and leftovers(path.parent) == []
    path.with_name(path.name + ".json").unlink()
    for _ in range(2):
        proc = load_in_child()
        assert proc.returncode == 0 and proc.stdout.splitlines()[0] == str(path), proc.stderr
        assert cc() == 2
    assert _record(path) == rec  # the compiler is deterministic: the same library again


def test_a_manifest_naming_a_function_the_library_lacks_is_one_line(cc, tmp_path):
    """Kills: the AttributeError traceback of a library that lacks a function its manifest
    declares (a manifest edited or regenerated without its sources)."""
    g = copy_sources(tmp_path / "generated")
    manifest = json.loads((g / "manifest.json").read_text())
    extra = dict(manifest["functions"][0], name=manifest["prefix"] + "not_in_the_library")
    manifest["functions"].append(extra)
    (g / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError) as err:
        load_library(g, precision="float")
    msg = str(err.value)
    assert "\n" not in msg and "not_in_the_library" in msg and str(g) in msg


# -- the wheel's prebuilt libraries ---------------------------------------------------------

@pytest.fixture
def wheel_libs(cc, tmp_path, monkeypatch):
    """A prebuilt float library with its index (as a wheel carries them), the loader pointed
    at it, and no compiler on PATH: ``(generated dir, lib dir, index)``."""
    g = copy_sources(tmp_path / "generated")
    lib_dir = tmp_path / "prebuilt"
    index = prebuild_libraries(g, lib_dir, precisions=("float",))
    monkeypatch.setattr(resources, "prebuilt_dir", lambda: lib_dir)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    return g, lib_dir, index


def _bad_indexes(lib_dir: Path, index: dict):
    entry = index["libraries"]["maglev_f32"]
    yield "[]", []
    yield "null", None
    yield "libraries: list", {"libraries": []}
    yield "entry: list", {"libraries": {"maglev_f32": []}}
    yield "no sha256", {"libraries": {"maglev_f32": {k: v for k, v in entry.items()
                                                     if k != "sha256"}}}
    yield "file outside", {"libraries": {"maglev_f32": dict(entry, file="../x.so")}}
    yield "sha256 of another file", {"libraries": {"maglev_f32": dict(entry, sha256="0" * 64)}}


def test_a_malformed_wheel_index_is_one_line(wheel_libs):
    """Kills: an index read without checking its shape (``[]``, ``null`` end in an
    AttributeError traceback) and an entry trusted without the library's own hash (or with
    a file outside the folder).  The good index is restored last (a control: a call that
    succeeds memoises its library for the process)."""
    g, lib_dir, index = wheel_libs
    for what, bad in _bad_indexes(lib_dir, index):
        (lib_dir / "index.json").write_text(json.dumps(bad))
        with pytest.raises(ValueError) as err:
            build_library(g, precision="float")
        msg = str(err.value)
        assert "\n" not in msg and str(lib_dir / "index.json") in msg, (what, msg)
    (lib_dir / "index.json").write_text(json.dumps(index))
    assert build_library(g, precision="float").parent == lib_dir


def test_a_prebuilt_file_that_is_not_the_recorded_library_is_refused(wheel_libs, tmp_path):
    """Kills: trusting the sources' hash alone (a truncated copy, or one byte changed, under
    the file the index names is loaded silently), and a size check instead of the hash."""
    g, lib_dir, index = wheel_libs
    path = lib_dir / index["libraries"]["maglev_f32"]["file"]
    good = path.read_bytes()
    assert index["libraries"]["maglev_f32"]["sha256"] == hashlib.sha256(good).hexdigest()
    mid = len(good) // 2
    for damage in (good[:mid], good[:mid] + bytes([good[mid] ^ 1]) + good[mid + 1:]):
        path.write_bytes(damage)
        with pytest.raises(ValueError) as err:
            build_library(g, precision="float")
        assert str(path) in str(err.value) and "\n" not in str(err.value)
    path.write_bytes(good)
    assert build_library(g, precision="float") == path
    with pytest.raises(CompilerNotFoundError):  # other sources: the prebuilt one is not used
        (g / "maglev_f32.h").write_text((g / "maglev_f32.h").read_text() + "/* edit */\n")
        build_library(g, precision="float")
