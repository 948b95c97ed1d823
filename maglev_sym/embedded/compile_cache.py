"""A content-addressed cache of the C harnesses' objects, programs and analyser outputs.

Every harness build of :mod:`maglev_sym.embedded` (sanitizer driver, fuzzer, PIL firmware
and host twin, cross objects, host warning checks, static analysis) and the tests that
compile the generated C go through :func:`compile_object`, :func:`link` and
:func:`cached_command`.  An entry's key is the SHA-256 of

* the compiler's (or analyser's) identity: its resolved path and ``--version`` output;
* the flags, without the ``-I`` folders (they vary from one build folder to the next);
* the bytes of the source and of every header it includes (``#include "..."`` and
  ``<...>`` found in the source's folder or the ``-I`` folders, recursively; system
  headers are the compiler's, covered by its identity).

So a generated translation unit is compiled once per flag set, however many harnesses
link it.  The cache folder is ``$MAGLEV_SYM_C_CACHE`` (the tests set one per test run,
shared by the pytest-xdist workers of that run, so nothing survives into the next run;
``python -m maglev_sym.embedded`` uses ``<build dir>/cache``), else a temporary folder
of this process.  An entry is built in a private temporary folder and renamed into place
(a folder rename is atomic): a reader sees a complete entry or none.  Builders of the
same key in several processes wait on one lock file (``fcntl.flock``), so the second
finds the first one's entry instead of compiling again.

Compiles and links have no wall-clock timeout: a loaded machine is slow, not wrong.

Run as a script (``python compile_cache.py cc ARGS...``: stdlib only, no package import)
it is a compiler launcher (CMake's ``CMAKE_C_COMPILER_LAUNCHER``): a single-source
``-c ... -o obj`` compile is served from the cache (with the ``-MF`` dependency file
written from the headers it hashed); anything else, or no ``$MAGLEV_SYM_C_CACHE``, runs
the command unchanged.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: the atomic rename alone keeps entries whole
    fcntl = None

__all__ = ["ENV", "cache_root", "tool_identity", "source_digest", "Built", "compile_object",
           "link", "cached_command", "CompileError", "included_headers", "launch"]

#: the environment variable naming the cache folder
ENV = "MAGLEV_SYM_C_CACHE"
_INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)
_PROCESS_ROOT: list[Path] = []


class CompileError(RuntimeError):
    """The compiler or linker failed (the message holds the command and its output)."""


def cache_root() -> Path:
    """``$MAGLEV_SYM_C_CACHE`` (created if needed), else this process's temporary folder."""
    env = os.environ.get(ENV)
    if env:
        root = Path(env)
        root.mkdir(parents=True, exist_ok=True)
        return root
    if not _PROCESS_ROOT:
        d = Path(tempfile.mkdtemp(prefix="maglev_c_cache_"))
        atexit.register(shutil.rmtree, d, True)
        _PROCESS_ROOT.append(d)
    return _PROCESS_ROOT[0]


@cache
def tool_identity(exe: str) -> str:
    """Resolved path and ``--version`` output of a program (compiler or analyser), asked of
    the resolved program so that ``cc`` and ``gcc`` (which name themselves in the output)
    are one compiler."""
    real = os.path.realpath(shutil.which(exe) or exe)
    p = subprocess.run([real, "--version"], capture_output=True, text=True)
    return f"{real}\n{p.stdout}{p.stderr}"


def _split_flags(flags) -> tuple[list[str], list[Path]]:
    """(flags without the include folders, the include folders in order)."""
    keep, inc = [], []
    it = iter(str(f) for f in flags)
    for f in it:
        if f == "-I":
            inc.append(Path(next(it)))
        elif f.startswith("-I"):
            inc.append(Path(f[2:]))
        else:
            keep.append(f)
    return keep, inc


def _includes(path: Path, dirs: list[Path], seen: dict) -> None:
    for kind, name in _INCLUDE.findall(path.read_text(errors="replace")):
        cands = ([path.parent] if kind == '"' else []) + dirs
        for d in cands:
            h = d / name
            if h.is_file():
                real = str(h.resolve())
                if real not in seen:
                    seen[real] = (name, hashlib.sha256(h.read_bytes()).hexdigest())
                    _includes(h, dirs, seen)
                break


def included_headers(src: Path, include_dirs: list[Path]) -> list[Path]:
    """The headers ``src`` includes from its folder and ``include_dirs`` (recursively)."""
    seen: dict = {}
    _includes(Path(src), [Path(d) for d in include_dirs], seen)
    return [Path(h) for h in seen]


def source_digest(src: Path, include_dirs: list[Path]) -> str:
    """SHA-256 of a source's name and bytes and of every header it includes (by name)."""
    src = Path(src)
    seen: dict = {}
    _includes(src, [Path(d) for d in include_dirs], seen)
    h = hashlib.sha256(src.name.encode() + b"\0" + src.read_bytes())
    for name, digest in sorted(seen.values()):
        h.update(f"\0{name}\0{digest}".encode())
    return h.hexdigest()


def _key(*parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:40]


@contextmanager
def _locked(lock: Path):
    # not following a link, as the library cache's lock (runtime.cache_trust.open_lock;
    # not imported: this file also runs alone, as a compiler launcher, on the stdlib)
    fd = os.open(lock, os.O_CREAT | os.O_RDWR | getattr(os, "O_NOFOLLOW", 0), 0o644)
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)  # released when fd is closed
        yield
    finally:
        os.close(fd)


def _entry(kind: str, key: str, build) -> Path:
    """The folder of entry ``key``: found, or made by ``build(tmp_folder)`` and renamed."""
    base = cache_root() / kind
    base.mkdir(parents=True, exist_ok=True)
    final = base / key
    if (final / "done").is_file():
        return final
    with _locked(base / f"{key}.lock"):
        if (final / "done").is_file():  # another process built it while we waited
            return final
        tmp = Path(tempfile.mkdtemp(dir=base, prefix=f".{key}."))
        try:
            build(tmp)
            (tmp / "done").write_text("")
            try:
                os.rename(tmp, final)
            except OSError:  # an entry without the lock (no fcntl) won the race: use it
                if not (final / "done").is_file():
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return final


@dataclass(frozen=True)
class Built:
    """A cached object or program: its path and the compiler's messages (warnings)."""

    path: Path
    stderr: str
    key: str


def _run_build(cmd: list[str], cwd: Path) -> str:
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd)
    if p.returncode != 0:
        raise CompileError(f"command failed ({p.returncode}): {' '.join(map(str, cmd))}\n"
                           f"{p.stdout[-4000:]}\n{p.stderr[-4000:]}")
    return p.stderr


def compile_object(cc: str, src: Path, flags, name: str | None = None) -> Built:
    """``cc flags -c src``, cached: the object ``<name or src stem>.o`` and its side files
    (``-fstack-usage``'s ``.su``, ``-fcallgraph-info``'s ``.ci``) in one cache entry.

    Raises :class:`CompileError` (not cached) when the compiler fails.
    """
    src = Path(src)
    keep, inc = _split_flags(flags)
    stem = name or src.stem
    key = _key("obj", tool_identity(cc), keep, source_digest(src, inc), stem)

    def build(tmp: Path) -> None:
        err = _run_build([cc, *map(str, flags), "-c", str(src), "-o", f"{stem}.o"], tmp)
        (tmp / "stderr.txt").write_text(err)
        (tmp / "meta.json").write_text(json.dumps({"compiler": cc, "source": str(src),
                                                   "flags": keep}))

    d = _entry("obj", key, build)
    return Built(d / f"{stem}.o", (d / "stderr.txt").read_text(), key)


def link(cc: str, objects: list[Built], flags=(), name: str = "a.out", libs=("-lm",),
         deps=()) -> Built:
    """``cc flags objects libs -o name``, cached by the objects' keys, the flags and the bytes
    of ``deps`` (files the flags name, such as a linker script)."""
    key = _key("exe", tool_identity(cc), [str(f) for f in flags], [o.key for o in objects],
               list(libs), name,
               [hashlib.sha256(Path(d).read_bytes()).hexdigest() for d in deps])

    def build(tmp: Path) -> None:
        err = _run_build([cc, *map(str, flags), *(str(o.path) for o in objects), *libs, "-o",
                          name], tmp)
        (tmp / "stderr.txt").write_text(err)

    d = _entry("exe", key, build)
    return Built(d / name, (d / "stderr.txt").read_text(), key)


def cached_command(cmd: list, sources: list[Path], key_args: list[str],
                   include_dirs: list[Path] = (), cwd: Path | None = None
                   ) -> subprocess.CompletedProcess:
    """Run ``cmd`` (an analyser) once per key: its program's identity, ``key_args`` (the
    options that change its output; no folder names) and the sources with their headers.
    Returns the recorded return code, stdout and stderr (whatever the return code)."""
    exe = str(cmd[0])
    key = _key("run", tool_identity(exe), list(key_args),
               [source_digest(Path(s), list(include_dirs)) for s in sources])

    def build(tmp: Path) -> None:
        p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd)
        (tmp / "result.json").write_text(json.dumps(
            {"returncode": p.returncode, "stdout": p.stdout, "stderr": p.stderr}))

    d = _entry("run", key, build)
    r = json.loads((d / "result.json").read_text())
    return subprocess.CompletedProcess([str(c) for c in cmd], r["returncode"], r["stdout"],
                                       r["stderr"])


#: options of the launcher's compiles that take the next argument
_WITH_ARG = {"-isystem", "-include", "-imacros", "-iquote", "-x", "-idirafter"}


def _parse_launch(args: list[str], cwd: Path):
    """(flags, source, object, depfile, dep target) of a ``-c`` compile, or None."""
    flags, src, out, dep, target = [], None, None, None, None
    it = iter(args)
    for a in it:
        if a in ("-o", "-c", "-MF", "-MT"):
            v = next(it, None)
            if v is None:
                return None
            src, out, dep, target = ((v if a == "-c" else src), (v if a == "-o" else out),
                                     (v if a == "-MF" else dep), (v if a == "-MT" else target))
        elif a in ("-MD", "-MMD"):
            continue
        elif a in _WITH_ARG:
            flags += [a, next(it, "")]
        elif a.startswith("-I") and len(a) > 2:
            flags.append(f"-I{(cwd / a[2:]).resolve()}")
        elif not a.startswith("-") or a.startswith("-M") or a in ("-E", "-S"):
            return None
        else:
            flags.append(a)
    if src is None or out is None or src.startswith("-"):
        return None
    return flags, (cwd / src).resolve(), cwd / out, dep and cwd / dep, target or out


def launch(argv: list[str]) -> int:
    """Run ``argv`` (a compiler command) through the cache when it is a plain ``-c`` compile."""
    cwd = Path.cwd()
    parsed = _parse_launch(argv[1:], cwd) if os.environ.get(ENV) and argv else None
    if parsed is not None:
        flags, src, out, dep, target = parsed
        try:
            built = compile_object(argv[0], src, flags, name=out.stem)
        except CompileError:
            parsed = None  # the real command reports the error itself
    if parsed is None:
        return subprocess.run(argv).returncode
    shutil.copyfile(built.path, out)
    if dep is not None:
        inc = [Path(f[2:]) for f in flags if f.startswith("-I")]
        deps = " ".join(str(h) for h in [src, *included_headers(src, inc)])
        dep.write_text(f"{target}: {deps}\n")
    sys.stderr.write(built.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(launch(sys.argv[1:]))
