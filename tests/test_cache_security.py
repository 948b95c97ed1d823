"""Nobody else can plant code in the build cache (issue 26, security): a cache folder others
can write, or that is not ours, is refused with one line; so is a cache file of another user,
a library that is a symbolic link and a lock that is one; a build killed with SIGKILL leaves
nothing behind once the next build ran.

The attacks are real files: a valid library whose constructor writes a marker file (the
code an attacker would run) owned by another uid (``os.chown``, we run as root), loaded by a
fresh process as the next ``simulate`` would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cache_helpers import (
    ELF,
    OTHER_UID,
    REPO,
    counting_cc,
    leftovers,
    load_in_child,
    planted_library,
    sine_reference,
)

from maglev_sym.runtime import cache_trust
from maglev_sym.runtime.build import build_library

needs_root = pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                                reason="giving a file to another uid needs root")


@pytest.fixture
def cc(tmp_path, monkeypatch):
    return counting_cc(tmp_path, monkeypatch)


def _one_line(err: BaseException) -> str:
    msg = str(err)
    assert "\n" not in msg and len(msg) < 400, msg
    return msg


@pytest.mark.parametrize("mode", [0o777, 0o1777, 0o770, 0o755], ids=oct)
def test_a_cache_folder_others_can_write_is_refused(cc, tmp_path, mode):
    """Kills: no permission check on the folder (a 0777 or 1777 cache is used as is:
    anybody could plant the library there), a check of the world bit only (0770 is
    accepted) and a check that refuses a sane folder (0755 must build)."""
    d = tmp_path / "cache"
    d.mkdir()
    d.chmod(mode)
    if mode & 0o022:
        with pytest.raises(ValueError) as err:
            build_library(precision="float")
        msg = _one_line(err.value)
        assert str(d) in msg and "writ" in msg and f"{mode:o}" in msg
        assert cc() == 0 and not any(d.glob("*.so"))
    else:
        assert build_library(precision="float").parent == d and cc() == 1


@needs_root
def test_a_cache_folder_of_another_user_is_refused(cc, tmp_path):
    """Kills: a check of the permission bits only (a 0755 folder of uid 65534 is theirs)."""
    d = tmp_path / "cache"
    d.mkdir(mode=0o755)
    os.chown(d, OTHER_UID, OTHER_UID)
    with pytest.raises(ValueError) as err:
        build_library(precision="float")
    msg = _one_line(err.value)
    assert str(d) in msg and str(OTHER_UID) in msg and cc() == 0


def _plant(path: Path, how: str, tmp_path: Path) -> Path:
    """Replace the cached library ``path`` by a planted one; return the constructor's marker."""
    marker = tmp_path / "constructor-ran"
    elsewhere = planted_library(tmp_path / "evil.so", marker)
    path.unlink()
    if how == "symlink":
        os.chown(elsewhere, OTHER_UID, OTHER_UID)
        path.symlink_to(elsewhere)
    else:
        os.replace(elsewhere, path)
        os.chown(path, OTHER_UID, OTHER_UID)
        if how == "world-writable folder":
            path.parent.chmod(0o777)
    return marker


@needs_root
@pytest.mark.parametrize("how", ["world-writable folder", "foreign owner", "symlink"])
def test_a_planted_library_never_runs(cc, tmp_path, how):
    """Kills: a loader that takes any ELF file under the cache name (the planted library's
    constructor runs as root at the next load), one that checks the folder but not each
    file's owner, and one that follows a symbolic link planted under the name.  The child
    process ends with one line naming the refused path, and the constructor never ran."""
    path = build_library(precision="float")
    marker = _plant(path, how, tmp_path)
    proc = load_in_child()
    assert not marker.exists(), "the planted library's constructor ran"
    assert proc.returncode != 0, proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert "UntrustedCacheError" in last and str(path.parent) in last, proc.stderr
    assert cc() == 1


@needs_root
@pytest.mark.parametrize("name", [".lock", "record"])
def test_a_cache_file_of_another_user_is_refused(cc, name):
    """Kills: an owner check on the library only: the lock or the library's record of
    another user would be trusted (whoever owns the record decides which hash is good).
    A fresh process loads, as the next ``simulate`` would."""
    path = build_library(precision="float")
    other = path.parent / ".lock" if name == ".lock" else path.with_name(path.name + ".json")
    os.chown(other, OTHER_UID, OTHER_UID)
    proc = load_in_child()
    assert proc.returncode != 0, proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert "UntrustedCacheError" in last and str(other) in last and str(OTHER_UID) in last
    assert cc() == 1


def test_a_lock_that_is_a_symlink_is_refused_and_its_target_not_created(cc, tmp_path):
    """Kills: opening the lock with O_CREAT and following links (the builder creates, as
    root, the file the link names: a way to create or truncate any file)."""
    d = tmp_path / "cache"
    d.mkdir(mode=0o700)
    target = tmp_path / "victim"
    (d / ".lock").symlink_to(target)
    with pytest.raises(ValueError) as err:
        build_library(precision="float")
    msg = _one_line(err.value)
    assert str(d / ".lock") in msg and "link" in msg
    assert not target.exists() and cc() == 0


_KILLED = """
from maglev_sym.runtime import cache_trust
from maglev_sym.runtime.build import build_library
build_library(precision="float")
"""


def test_a_build_killed_with_sigkill_leaves_nothing_after_the_next_build(cc, tmp_path):
    """Kills: no cleaning of the ``.build.*`` folders (one is left forever by each build
    killed with -9).  The killed build's compiler waits until killed, so its temporary
    folder exists when the process group is killed; the next build removes it (nobody
    holds the lock)."""
    hang = tmp_path / "hangcc"
    started = tmp_path / "started"
    hang.write_text(f'#!/bin/sh\ncase "$*" in *--version*) exit 0;; esac\ntouch "{started}"\n'
                    "exec sleep 600\n")
    hang.chmod(0o755)
    env = dict(os.environ, CC=str(hang), PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-c", _KILLED], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while not started.exists():
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    d = tmp_path / "cache"
    assert any(p.name.startswith(".build.") for p in d.iterdir())
    path = build_library(precision="float")
    assert path.read_bytes()[:4] == ELF and cc() == 1
    assert leftovers(d) == []


def test_the_cli_refuses_a_world_writable_cache_with_one_line_and_exit_2(tmp_path):
    """Kills: a refusal that ends in a traceback (exit 1) instead of the CLI's one line and
    exit 2, and a CLI that builds into the folder anyway."""
    d = tmp_path / "cache"
    d.mkdir()
    d.chmod(0o777)
    env = dict(os.environ, MAGLEV_SYM_BUILD_DIR=str(d), PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "maglev_sym", "simulate", "--t-final", "0.01"],
                          env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert str(d) in lines[0] and not any(d.glob("*.so"))


def test_a_sane_cache_still_loads(cc):
    """Control for the tests above: a folder made by the cache itself passes every check
    (a fresh process builds nothing more and evaluates the sine reference)."""
    path = build_library(precision="float")
    proc = load_in_child()
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.splitlines()
    assert out[0] == str(path) and cc() == 1
    got = [float(v) for v in out[1].split()]
    assert got == pytest.approx(sine_reference(), rel=1e-6)


@pytest.mark.parametrize("lock_held", [True, False], ids=["lock held", "no fcntl"])
def test_stale_build_folders_are_cleaned_by_age_or_under_the_lock(tmp_path, lock_held):
    """Kills: cleaning without the lock and regardless of age (a running build's folder
    removed under it), never cleaning by age where there is no ``fcntl``, removing a probe
    file of a process that is checking the folder (made without the lock), and removing
    what is not a build's leftover."""
    d = tmp_path / "cache"
    d.mkdir(mode=0o700)
    old = time.time() - 2 * cache_trust.STALE_SECONDS
    for name in (".build.old", ".build.young"):
        (d / name).mkdir()
        (d / name / "libmaglev.so").write_bytes(ELF)
    casadi_tmp = ".casadi-maglev_nested-0123.casadi.xyz.tmp"  # a killed CasADi cache write
    for name in (".probe.old", ".probe.young", ".libmaglev-1.so.abc.tmp", "libmaglev-1.so",
                 "notes.txt", casadi_tmp):
        (d / name).write_text("")
    for name in (".build.old", ".probe.old"):
        os.utime(d / name, (old, old))
    removed = cache_trust.clean_stale(d, lock_held=lock_held)
    want = {".build.old", ".probe.old"} | ({".build.young", ".libmaglev-1.so.abc.tmp",
                                            casadi_tmp} if lock_held else set())
    assert set(removed) == want
    assert {p.name for p in d.iterdir()} == {".build.young", ".probe.young",
                                             ".libmaglev-1.so.abc.tmp", "libmaglev-1.so",
                                             "notes.txt", casadi_tmp} - want
