"""The harnesses' compile cache (``maglev_sym.embedded.compile_cache``): what its key holds,
that a key is built once across processes with no partial entry seen, that failures are
not cached, and the CMake launcher.  A fake compiler (a shell script that logs its calls)
makes every case instant."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from maglev_sym.embedded import compile_cache as cc_

FAKE = """#!/bin/sh
# a compiler that logs each call, writes its -o file and says its version
if [ "$1" = "--version" ]; then echo "fake-cc {version}"; exit 0; fi
echo "$@" >> "{log}"
[ -n "$FAKE_SLEEP" ] && sleep "$FAKE_SLEEP"
[ -n "$FAKE_FAIL" ] && {{ echo "error: told to fail" >&2; exit 1; }}
out=""; prev=""
for a in "$@"; do [ "$prev" = "-o" ] && out="$a"; prev="$a"; done
[ -n "$out" ] && printf 'object %s\\n' "$*" > "$out"
echo "warning: fake" >&2
exit 0
"""


def _fake(tmp_path: Path, version: str = "1") -> tuple[str, Path]:
    log = tmp_path / f"log{version}.txt"
    exe = tmp_path / f"fakecc{version}"
    exe.write_text(FAKE.format(version=version, log=log))
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    log.write_text("")
    return str(exe), log


def _calls(log: Path) -> int:
    return len(log.read_text().splitlines())


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A source including a header, in its own cache folder."""
    monkeypatch.setenv(cc_.ENV, str(tmp_path / "cache"))
    src = tmp_path / "src"
    src.mkdir()
    (src / "a.h").write_text("#define A 1\n")
    (src / "a.c").write_text('#include "a.h"\nint a(void);\nint a(void) { return A; }\n')
    return src


def test_a_key_is_built_once_and_holds_source_headers_flags_compiler(tmp_path, tree):
    """Kills a key without the source bytes, the included headers, the flags or the
    compiler's identity (a stale object served), and one with the -I folders (no reuse
    between build folders)."""
    cc, log = _fake(tmp_path)
    a = cc_.compile_object(cc, tree / "a.c", ["-O2", f"-I{tree}"])
    assert a.path.read_text().startswith("object") and a.stderr == "warning: fake\n"
    copy = tmp_path / "copy"
    copy.mkdir()
    for f in ("a.h", "a.c"):
        (copy / f).write_bytes((tree / f).read_bytes())
    assert cc_.compile_object(cc, copy / "a.c", ["-O2", f"-I{copy}"]).path == a.path
    assert _calls(log) == 1
    (copy / "a.h").write_text("#define A 2\n")  # a header
    b = cc_.compile_object(cc, copy / "a.c", ["-O2", f"-I{copy}"])
    c = cc_.compile_object(cc, tree / "a.c", ["-O1", f"-I{tree}"])  # the flags
    cc2, log2 = _fake(tmp_path, "2")
    d = cc_.compile_object(cc2, tree / "a.c", ["-O2", f"-I{tree}"])  # the compiler
    (tree / "a.c").write_text((tree / "a.c").read_text() + "\n")  # the source
    e = cc_.compile_object(cc, tree / "a.c", ["-O2", f"-I{tree}"])
    assert len({a.path, b.path, c.path, d.path, e.path}) == 5
    assert _calls(log) == 4 and _calls(log2) == 1


def test_a_failed_build_is_not_cached(tmp_path, tree, monkeypatch):
    cc, log = _fake(tmp_path)
    monkeypatch.setenv("FAKE_FAIL", "1")
    with pytest.raises(cc_.CompileError, match="told to fail"):
        cc_.compile_object(cc, tree / "a.c", [])
    monkeypatch.delenv("FAKE_FAIL")
    assert cc_.compile_object(cc, tree / "a.c", []).path.is_file()
    assert _calls(log) == 2
    assert not [p for p in (tmp_path / "cache" / "obj").iterdir()
                if p.name.startswith(".")]  # no temporary left behind


def _build(args):
    cc, src, root = args
    os.environ[cc_.ENV] = root
    os.environ["FAKE_SLEEP"] = "1"
    b = cc_.compile_object(cc, Path(src), [])
    return b.path, b.path.read_text()


def test_two_processes_building_one_key_build_it_once(tmp_path, tree):
    """Two builders of the same key (pytest-xdist workers): one compiles, the other waits
    on the lock and takes its entry; both see the complete object."""
    cc, log = _fake(tmp_path)
    with ProcessPoolExecutor(2) as pool:
        got = list(pool.map(_build, [(cc, str(tree / "a.c"), str(tmp_path / "cache"))] * 2))
    assert got[0] == got[1] and got[0][1].startswith("object")
    assert _calls(log) == 1


def test_links_and_analyser_runs_are_cached(tmp_path, tree):
    cc, log = _fake(tmp_path)
    o = cc_.compile_object(cc, tree / "a.c", [])
    ld = tmp_path / "ld.script"
    ld.write_text("one")
    x = cc_.link(cc, [o], ["-T", str(ld)], "prog", deps=[ld])
    assert cc_.link(cc, [o], ["-T", str(ld)], "prog", deps=[ld]).path == x.path
    ld.write_text("two")  # a file the flags name
    assert cc_.link(cc, [o], ["-T", str(ld)], "prog", deps=[ld]).path != x.path
    r1 = cc_.cached_command([cc, "-fsyntax-only", tree / "a.c"], [tree / "a.c"], ["-fsyntax-only"])
    r2 = cc_.cached_command([cc, "-fsyntax-only", tree / "a.c"], [tree / "a.c"], ["-fsyntax-only"])
    assert (r1.returncode, r1.stderr) == (r2.returncode, r2.stderr) == (0, "warning: fake\n")
    assert _calls(log) == 4  # object, two links, one analyser run


def test_the_launcher_serves_a_cmake_compile_and_writes_its_depfile(tmp_path, tree):
    """As CMake's compiler launcher: a second build folder gets the first one's object,
    with a dependency file naming the source and its header; a non-compile passes through."""
    cc, log = _fake(tmp_path)
    script = cc_.__file__
    env = dict(os.environ, **{cc_.ENV: str(tmp_path / "cache")})
    for b in ("b1", "b2"):
        (tmp_path / b).mkdir()
        subprocess.run([sys.executable, script, cc, f"-I{tree}", "-O3", "-MD", "-MT", "x.c.o",
                        "-MF", "x.c.o.d", "-o", "x.c.o", "-c", str(tree / "a.c")],
                       cwd=tmp_path / b, env=env, check=True)
        assert (tmp_path / b / "x.c.o").read_text().startswith("object")
        assert (tmp_path / b / "x.c.o.d").read_text() == \
            f"x.c.o: {(tree / 'a.c').resolve()} {(tree / 'a.h').resolve()}\n"
    assert _calls(log) == 1
    subprocess.run([sys.executable, script, cc, "x.o", "-o", "prog"], cwd=tmp_path / "b1",
                   env=env, check=True)  # a link: run as is
    assert _calls(log) == 2


def test_a_lock_that_is_a_link_is_not_followed(tmp_path):
    """Kills opening an entry's lock with O_CREAT following links (issue 26, the library
    cache's lock; the same here): a planted link would make the builder create its target."""
    target = tmp_path / "elsewhere" / "created-by-the-builder"
    target.parent.mkdir()
    lock = tmp_path / "key.lock"
    lock.symlink_to(target)
    with pytest.raises(OSError):
        with cc_._locked(lock):
            pass
    assert not target.exists()
