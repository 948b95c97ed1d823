"""Compile the generated C (API and simulator) into a shared library, or find a prebuilt one.

:func:`build_library` returns, in this order of preference:

1. the library a wheel carries (``maglev_sym/_data/lib``), if it was compiled from sources
   byte-identical to the ones in use (checked by their SHA-256, see
   :func:`maglev_sym.runtime.resources.find_prebuilt`) and no extra flags are asked for;
2. a library in the build cache (``$MAGLEV_SYM_BUILD_DIR``, else the user cache folder,
   ``~/.cache/maglev_sym`` on Linux), compiled on first use.  Its name holds a hash of
   the sources, compiler and flags, so a rebuilt library is never confused with a stale
   one that is already loaded.

The cache is safe across threads and processes (one lock file per cache folder, taken
with ``fcntl.flock`` where available, plus a lock per process; each compilation goes to
its own temporary folder and is renamed into place, and what a killed build left is
removed by the next build), it repairs itself (a library whose SHA-256 differs from its
record is rebuilt; ``force=True`` rebuilds one that failed to load), and a cache folder
that cannot be written is replaced, with one warning, by a temporary folder.  Nobody else
can plant code in it: a folder or file another user could have written is refused with
:class:`UntrustedCacheError` (see :mod:`maglev_sym.runtime.cache_trust`).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path

from ..files.atomic_io import atomic_write_text, atomic_writer
from . import cache_trust, resources
from .cache_trust import UntrustedCacheError
from .library_errors import (
    NO_SPACE,
    CompilerNotFoundError,
    LibraryUnavailableError,
    MissingSourcesError,
    NoSpaceError,
    no_space_error,
)

try:
    import fcntl
except ImportError:  # not POSIX: the per-process lock and unique temporaries remain
    fcntl = None

__all__ = ["STRICT_FLAGS", "LIBRARY_FLAGS", "CompilerNotFoundError", "UntrustedCacheError",
           "LibraryUnavailableError", "MissingSourcesError", "NoSpaceError",
           "find_compiler",
           "library_sources", "build_library", "default_generated_dir", "compile_check",
           "cache_dir", "cached_file", "prebuild_libraries"]

STRICT_FLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
#: flags of every shared library (cached or prebuilt), before any extra flags
LIBRARY_FLAGS = STRICT_FLAGS + ["-fPIC", "-shared"]
PACKAGE_DIR = resources.PACKAGE_DIR
PRECISIONS = ("double", "float")


def default_generated_dir() -> Path:
    """The ``generated/`` folder in use (see :func:`maglev_sym.runtime.resources.generated_dir`)."""
    return resources.generated_dir()


def find_compiler() -> str:
    """The C compiler to use: ``$CC``, else cc / gcc / clang on PATH."""
    for cand in [os.environ.get("CC"), "cc", "gcc", "clang"]:
        if cand and shutil.which(cand):
            return cand
    raise CompilerNotFoundError(
        "no C compiler found: install gcc or clang (Debian: apt-get install gcc) or set $CC")


def _stem(g: Path, stem: str | None) -> str:
    """``stem``, or the default plant's (the prefix of ``g/manifest.json``): this module
    names libraries by their generated files only, so the wheel's build hook can import it
    without the plant declarations (NumPy, SymPy)."""
    return stem if stem is not None else resources.default_stem(g)


def _check_precision(precision: str) -> None:
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be 'double' or 'float', got {precision!r}")


def _sources(g: Path, stem: str, precision: str) -> list[Path]:
    _check_precision(precision)
    srcs = ([g / f"{stem}.c", g / f"{stem}_sim.c", g / f"{stem}_casadi.c", g / f"{stem}_fw.c"]
            if precision == "double" else [g / f"{stem}_f32.c", g / f"{stem}_fw_f32.c"])
    missing = [s for s in srcs if not s.exists()]
    if missing:
        raise MissingSourcesError(
            errno.ENOENT, f"missing C sources {[str(m) for m in missing]}: in a source checkout run "
            "`make codegen`; otherwise install the maglev_sym wheel (it carries generated/) "
            "or point $MAGLEV_SYM_GENERATED at a generated/ folder")
    return srcs


def library_sources(generated_dir: Path | None = None, precision: str = "double",
                    stem: str | None = None) -> list[Path]:
    """C sources of a plant's library (``stem``: its files' stem, ``Plant.file_stem``;
    default the default plant's): double = API + simulator; float = float API."""
    _check_precision(precision)
    g = Path(generated_dir or default_generated_dir())
    return _sources(g, _stem(g, stem), precision)


def _headers(g: Path, stem: str) -> list[Path]:
    return [h for h in (g / f"{stem}.h", g / f"{stem}_f32.h", g / f"{stem}_sim.h",
                        g / f"{stem}_fw.h", g / f"{stem}_fw_f32.h") if h.exists()]


def _tag(stem: str, precision: str) -> str:
    return stem + ("" if precision == "double" else "_f32")


def cache_dir() -> Path:
    """The build cache folder in use: the preferred one, or this process's temporary fallback.

    The preferred folder is :func:`maglev_sym.runtime.resources.default_cache_dir`; when it cannot
    be created or written, a temporary folder replaces it (with one warning per process).
    """
    return _writable(resources.default_cache_dir())


#: per process: unwritable cache folder -> its temporary replacement
_FALLBACK: dict[str, Path] = {}
_PROCESS_LOCK = threading.RLock()


def _new_lock_in_child() -> None:  # a fork may happen while another thread holds the lock
    global _PROCESS_LOCK
    _PROCESS_LOCK = threading.RLock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock_in_child)


def _writable(d: Path) -> Path:
    """``d`` if it can be written (created ``0700`` if missing), else this process's temporary
    replacement; :class:`UntrustedCacheError` if another user could write it."""
    d = Path(d)
    with _PROCESS_LOCK:
        if str(d) in _FALLBACK:
            return _FALLBACK[str(d)]
        try:
            d.mkdir(mode=0o700, parents=True, exist_ok=True)
            cache_trust.check_folder(d)
            fd, probe = tempfile.mkstemp(dir=d, prefix=".probe.")
            os.close(fd)
            os.unlink(probe)
            os.close(cache_trust.open_lock(d))  # e.g. another user's: PermissionError
            return d
        except OSError as err:
            tmp = Path(tempfile.mkdtemp(prefix="maglev_sym-cache-"))
            _FALLBACK[str(d)] = tmp
            warnings.warn(f"maglev_sym: the build cache {d} cannot be written ({err}); "
                          f"compiling into the temporary folder {tmp} instead (set "
                          "$MAGLEV_SYM_BUILD_DIR to a writable folder to keep the libraries)",
                          RuntimeWarning, stacklevel=3)
            return tmp


@contextmanager
def _locked(d: Path):
    """Exclusive lock on folder ``d``: among this process's threads and among processes."""
    with _PROCESS_LOCK:
        fd = cache_trust.open_lock(d)  # not following a link
        try:
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX)  # released when fd is closed
            yield
        finally:
            os.close(fd)


def _compile(cc: str, flags: list[str], include: Path, srcs: list[Path], out: Path) -> str:
    """Compile into a private temporary folder of ``out``'s folder, then write ``out``
    atomically; return the SHA-256 of the bytes written."""
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".build.") as work:
        tmp = Path(work) / out.name
        cmd = [cc, *flags, f"-I{include}", *map(str, srcs), "-o", str(tmp), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 and "No space left on device" in proc.stderr:
            raise no_space_error(out.parent, out.name)
        if proc.returncode != 0 or not resources.looks_like_library(tmp):
            raise RuntimeError(f"compilation failed:\n{' '.join(cmd)}\n{proc.stderr}")
        data = tmp.read_bytes()
        with atomic_writer(out, "wb", file_mode=0o755) as fh:
            fh.write(data)
    return hashlib.sha256(data).hexdigest()


def _build_recorded(out: Path, expect: dict, build) -> tuple:
    """``build(out)`` (returns the library's SHA-256), then its record, written atomically
    after the library (a build killed in between leaves a library without a record: rebuilt
    next time); return the library's stat signature."""
    digest = build(out)
    size = out.stat().st_size
    atomic_write_text(cache_trust.record_path(out),
                      json.dumps(dict(expect, sha256=digest, size=size), indent=1) + "\n")
    sig = cache_trust.verify(out, expect)
    if sig is None:
        raise RuntimeError(f"the library {out} changed while it was being recorded")
    return sig


def cached_file(name: str, expect: dict, force: bool, build) -> tuple[Path, tuple]:
    """The cached file ``name`` (a library, a CasADi function) and its stat signature: found
    and matching its record (``expect``: the fields the record must hold), or written by
    ``build(path)`` (which returns the SHA-256 of the bytes it wrote) under the lock.

    Raises :class:`UntrustedCacheError` if the folder or a file of it could have been
    written by another user.
    """
    folder = resources.default_cache_dir()
    preferred = folder / name
    if folder.is_dir():
        cache_trust.check_folder(folder)
        sig = None if force else cache_trust.verify(preferred, expect)
        if sig is not None:
            return preferred, sig  # also from a read-only cache
    d = _writable(folder)
    out = d / name
    try:
        with _locked(d):
            cache_trust.clean_stale(d, lock_held=fcntl is not None)
            sig = None if force else cache_trust.verify(out, expect)  # another builder first?
            if sig is None:
                sig = _build_recorded(out, expect, build)
    except OSError as err:  # a full disk while writing the library or its record
        if err.errno in NO_SPACE and not isinstance(err, NoSpaceError):
            raise no_space_error(d, name) from None
        raise
    return out, sig


#: build_library results of this process: (sources' stat signature, flags, precision, $CC,
#: cache folder) -> (path, the library's stat signature when its hash was checked)
_BUILT: dict = {}


def _signature(paths: list[Path]) -> tuple:
    return tuple((str(p), p.stat().st_mtime_ns, p.stat().st_size) for p in paths)


def build_library(generated_dir: Path | None = None, extra_flags: list[str] | None = None,
                  precision: str = "double", stem: str | None = None, force: bool = False
                  ) -> Path:
    """Return the path of a plant's shared library: prebuilt, cached, or compiled now.

    Parameters
    ----------
    generated_dir : Path, optional
        Folder of the generated C (default :func:`default_generated_dir`).
    extra_flags : list of str, optional
        Compiler flags after :data:`LIBRARY_FLAGS` (a prebuilt library is then not used).
    precision : {"double", "float"}
        ``"double"``: API + simulator + CasADi ABI; ``"float"``: the float API.
    stem : str, optional
        The plant's file stem (``Plant.file_stem``: ``maglev``, ``ball``); default the
        default plant's (``generated_dir/manifest.json``).
    force : bool
        Skip the prebuilt and the cached library and compile again (used when loading the
        library failed).

    Returns
    -------
    Path
        A library whose SHA-256 was checked (against its record in the cache, or the
        wheel's index).  Within a process the sources and the library are hashed once
        (keyed by their size and mtime); a later call checks, with one ``stat``, that the
        library is still the file it hashed, and hashes it again if not.

    Raises
    ------
    MissingSourcesError
        A ``FileNotFoundError``: the C sources are missing.
    CompilerNotFoundError
        Compilation is needed and no C compiler is found.
    NoSpaceError
        An ``OSError``: the build cache's disk is full.
    (All three are :class:`LibraryUnavailableError`: one line a user can act on.)
    RuntimeError
        The compiler failed.
    UntrustedCacheError
        A ``ValueError``: the cache folder or a file of it could have been written by
        another user, or the wheel's library index is malformed or names a file that is
        not the library it records (see :mod:`maglev_sym.runtime.cache_trust`).
    """
    _check_precision(precision)
    g = Path(generated_dir or default_generated_dir())
    stem = _stem(g, stem)
    srcs = _sources(g, stem, precision)
    deps = srcs + _headers(g, stem)
    extra = list(extra_flags or [])
    key = (_signature(deps), tuple(extra), precision, os.environ.get("CC"),
           str(resources.default_cache_dir()))
    hit = _BUILT.get(key)
    if not force and hit is not None and cache_trust.unchanged(*hit):
        return hit[0]
    digest = resources.sources_digest(deps)
    tag = _tag(stem, precision)
    prebuilt = None if force or extra else resources.verified_prebuilt(tag, digest)
    if prebuilt is not None:
        _BUILT[key] = prebuilt
        return prebuilt[0]
    try:
        cc = find_compiler()
    except CompilerNotFoundError as err:
        why = ("the prebuilt or cached library could not be loaded" if force else
               "no prebuilt library matches them: install the maglev_sym wheel for this "
               "platform" + (", or unset $MAGLEV_SYM_GENERATED"
                             if os.environ.get("MAGLEV_SYM_GENERATED") else ""))
        raise CompilerNotFoundError(
            f"{err}; the library {tag} for the sources in {g} must be compiled ({why})"
        ) from None
    flags = LIBRARY_FLAGS + extra
    h = hashlib.sha256(digest.encode())
    h.update(" ".join([cc] + flags).encode())
    name = f"lib{tag}-{h.hexdigest()[:16]}.so"
    expect = {"library": name, "sources_sha256": digest, "compiler": cc, "flags": flags}
    out, sig = cached_file(name, expect, force, lambda path: _compile(cc, flags, g, srcs, path))
    _BUILT[key] = (out, sig)
    return out


def prebuild_libraries(generated_dir: Path, out_dir: Path, cc: str | None = None,
                       precisions: tuple[str, ...] = PRECISIONS) -> dict:
    """Compile every plant's double and float library from ``generated_dir`` into ``out_dir``.

    Used at wheel build time.  Writes ``out_dir/index.json`` (read by
    :func:`maglev_sym.runtime.resources.find_prebuilt`): per library its file and that file's
    SHA-256, the SHA-256 of the sources and headers, the compiler and its flags.

    Parameters
    ----------
    generated_dir : Path
        The copy of ``generated/`` that goes into the wheel.
    out_dir : Path
        Created if needed.
    cc : str, optional
        Compiler (default :func:`find_compiler`).
    precisions : tuple of str
        Which libraries of each plant (default both).

    Returns
    -------
    dict
        The index.
    """
    g, out_dir = Path(generated_dir), Path(out_dir)
    for precision in precisions:
        _check_precision(precision)
    stems = resources.manifest_stems(g)
    if not stems:
        raise FileNotFoundError(f"generated_dir {g}: no manifest*.json (run `make codegen`)")
    cc = cc or find_compiler()
    out_dir.mkdir(parents=True, exist_ok=True)
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    libs = {}
    for stem in stems:
        for precision in precisions:
            srcs = _sources(g, stem, precision)
            digest = resources.sources_digest(srcs + _headers(g, stem))
            tag = _tag(stem, precision)
            name = f"lib{tag}-{digest[:16]}.so"
            sha = _compile(cc, LIBRARY_FLAGS, g, srcs, out_dir / name)
            libs[tag] = {"file": name, "sha256": sha, "sources_sha256": digest,
                         "precision": precision,
                         "sources": [s.name for s in srcs], "compiler": cc,
                         "compiler_version": version.splitlines()[0] if version else "",
                         "flags": LIBRARY_FLAGS}
    index = {"libraries": libs}
    atomic_write_text(out_dir / resources.PREBUILT_INDEX, json.dumps(index, indent=2) + "\n")
    return index


def compile_check(sources: list[Path], include_dirs: list[Path], flags: list[str] | None = None
                  ) -> subprocess.CompletedProcess:
    """Compile ``sources`` to objects (discarded) with the strict flags; return the process."""
    cc = find_compiler()
    cmd = [cc, *(flags or STRICT_FLAGS), "-c", *[f"-I{d}" for d in include_dirs]]
    results = None
    with tempfile.TemporaryDirectory(prefix="maglev_sym-check-") as work:
        out = Path(work) / "compile_check.o"
        for s in sources:
            results = subprocess.run(cmd + [str(s), "-o", str(out)], capture_output=True,
                                     text=True)
            if results.returncode != 0:
                return results
    return results
