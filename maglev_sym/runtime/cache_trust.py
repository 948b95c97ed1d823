"""What the build cache checks before it trusts a file: nobody else can plant code in it.

A shared library runs code when it is loaded (its constructors), so a library is loaded
only from a cache folder that no other user can write, only if it is a regular file of
ours, and only if its SHA-256 equals the one recorded when it was built from the sources
in use:

* the folder (:func:`check_folder`) must be owned by the user (or root) and not writable
  by group or others; if it is a symbolic link, the link must be the user's too;
* every cache file (library, record, lock) must be a regular file (not a link: opened with
  ``O_NOFOLLOW``) owned by the user or root;
* a library's record (:func:`record_path`, JSON written atomically after the library)
  holds its SHA-256 and size, the SHA-256 of its sources and headers, its compiler and
  flags; :func:`verify` compares the record with what the caller expects and the file's
  hash with the record (a damaged, truncated, foreign or unrecorded library is rebuilt);
* the lock (:func:`open_lock`) is opened without following links.

A check that fails because of another user raises :class:`UntrustedCacheError` (a
``ValueError``: the CLI prints its one line and exits 2); damage of our own files is
repaired by rebuilding.  On systems without ``os.geteuid`` (Windows) the owner and mode
checks are skipped; the hashes are always checked.

This module uses the standard library only (the wheel build hook imports it).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import stat
import time
from pathlib import Path

__all__ = ["UntrustedCacheError", "check_folder", "open_lock", "file_sha256", "record_path",
           "read_record", "verify", "unchanged", "clean_stale", "STALE_SECONDS"]

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_FLAGS = getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0) | _NOFOLLOW
_POSIX = hasattr(os, "geteuid")
#: a ``.build.*`` folder or temporary file older than this (s) is stale even when the lock
#: cannot tell (no ``fcntl``)
STALE_SECONDS = 3600.0
_LINK_ERRNOS = {errno.ELOOP, getattr(errno, "EMLINK", errno.ELOOP)}


class UntrustedCacheError(ValueError):
    """A cache folder or file that another user could have written: refused, never loaded."""


def _owners() -> set[int]:
    return {os.geteuid(), 0}


def _owner_check(path, st: os.stat_result, what: str) -> None:
    if _POSIX and st.st_uid not in _owners():
        raise UntrustedCacheError(
            f"maglev_sym: refusing {what} {path}: it belongs to uid {st.st_uid}, not to you "
            f"(uid {os.geteuid()}) or root; another user may have planted it: remove it "
            "(the cache rebuilds it) or set $MAGLEV_SYM_BUILD_DIR to a folder of yours")


def check_folder(d: Path) -> None:
    """Refuse cache folder ``d`` (an existing folder) if another user can write it.

    Raises
    ------
    UntrustedCacheError
        ``d`` (or the link ``d`` is) belongs to another user, or is writable by group or
        others (also with the sticky bit: anybody could add a library that is not there yet).
    """
    if not _POSIX:
        return
    st = os.lstat(d)
    if stat.S_ISLNK(st.st_mode):
        _owner_check(d, st, "the build cache link")
        st = os.stat(d)
    _owner_check(d, st, "the build cache")
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o022:
        who = " and ".join(w for w, bit in (("group", 0o020), ("others", 0o002)) if mode & bit)
        raise UntrustedCacheError(
            f"maglev_sym: refusing the build cache {d}: it is writable by {who} (mode "
            f"{mode:o}), who could plant a library in it: run `chmod go-w {d}` or set "
            "$MAGLEV_SYM_BUILD_DIR to a folder only you can write")
    lock = Path(d) / ".lock"
    try:
        lst = os.lstat(lock)
    except FileNotFoundError:
        return
    _regular(lock, lst, "the lock")


def _regular(path, st: os.stat_result, what: str) -> None:
    if stat.S_ISLNK(st.st_mode):
        raise UntrustedCacheError(
            f"maglev_sym: refusing {what} {path}: it is a symbolic link (the cache writes "
            "regular files only; another user may have planted it): remove it")
    if not stat.S_ISREG(st.st_mode):
        raise UntrustedCacheError(f"maglev_sym: refusing {what} {path}: not a regular file")
    _owner_check(path, st, what)


def _open(path: Path, flags: int, what: str, mode: int = 0o600) -> int | None:
    """fd of ``path`` opened without following a link, checked to be a regular file of ours;
    None if it does not exist (and ``flags`` does not create it)."""
    try:
        fd = os.open(path, flags | _FLAGS, mode)
    except FileNotFoundError:
        return None
    except OSError as err:
        if err.errno in _LINK_ERRNOS and os.path.islink(path):
            _regular(path, os.lstat(path), what)
        raise
    try:
        _regular(path, os.fstat(fd), what)
    except BaseException:
        os.close(fd)
        raise
    return fd


def open_lock(d: Path) -> int:
    """Open (create) the lock file of folder ``d`` without following a link; return its fd.

    Raises
    ------
    UntrustedCacheError
        The lock is a symbolic link (its target is not created), not a regular file, or
        another user's.
    OSError
        The folder cannot be written.
    """
    return _open(Path(d) / ".lock", os.O_RDWR | os.O_CREAT, "the lock", 0o644)


def _hash_fd(fd: int) -> tuple[str, int]:
    h, n = hashlib.sha256(), 0
    with open(fd, "rb", closefd=False) as fh:
        while chunk := fh.read(1 << 20):
            h.update(chunk)
            n += len(chunk)
    return h.hexdigest(), n


def _signature(st: os.stat_result) -> tuple:
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def file_sha256(path: Path, follow: bool = True) -> tuple[str, tuple]:
    """SHA-256 (hex) of file ``path`` and its stat signature (see :func:`unchanged`).

    ``follow=False``: opened without following a link and checked to be a regular file of
    ours (:class:`UntrustedCacheError` otherwise).
    """
    if follow:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    else:
        fd = _open(Path(path), os.O_RDONLY, "the library")
        if fd is None:
            raise FileNotFoundError(errno.ENOENT, "no such file", str(path))
    try:
        digest, _ = _hash_fd(fd)
        return digest, _signature(os.fstat(fd))
    finally:
        os.close(fd)


def unchanged(path: Path, signature: tuple) -> bool:
    """True if ``path`` is still the file whose signature (device, inode, size, mtime and
    ctime: any rewrite, rename over it, chmod or chown changes one) was ``signature``; a link
    put in its place is a change (its own signature is compared)."""
    try:
        return _signature(os.lstat(path)) == signature
    except OSError:
        return False


def record_path(library: Path) -> Path:
    """The record of ``library``: ``<library>.json`` beside it."""
    return Path(library).with_name(Path(library).name + ".json")


def read_record(library: Path) -> dict | None:
    """The parsed record of ``library`` (a regular file of ours), or None if it is missing
    or not a JSON object."""
    path = record_path(library)
    fd = _open(path, os.O_RDONLY, "the record")
    if fd is None:
        return None
    try:
        with open(fd, "rb", closefd=False) as fh:
            data = fh.read(1 << 16)
    finally:
        os.close(fd)
    try:
        record = json.loads(data)
    except ValueError:
        return None
    return record if isinstance(record, dict) else None


def verify(library: Path, expect: dict) -> tuple | None:
    """Check the cached ``library`` against its record; return its stat signature if good.

    Parameters
    ----------
    library : Path
        A cached library.
    expect : dict
        The fields its record must hold (its name, the sources' SHA-256, compiler, flags).

    Returns
    -------
    tuple or None
        None (rebuild it) when the library or its record is missing, the record differs
        from ``expect`` or the library's SHA-256 or size differs from the record's.

    Raises
    ------
    UntrustedCacheError
        The library or its record is a link, not a regular file, or another user's.
    """
    fd = _open(Path(library), os.O_RDONLY, "the library")
    if fd is None:
        return None
    try:
        record = read_record(library)
        if record is None or any(record.get(k) != v for k, v in expect.items()):
            return None
        st = os.fstat(fd)
        if st.st_size != record.get("size"):
            return None  # truncated or grown: no need to hash it
        digest, _ = _hash_fd(fd)
        return _signature(st) if digest == record.get("sha256") else None
    finally:
        os.close(fd)


def _stale(name: str) -> bool:
    # temporaries of the libraries, their records and the serialized CasADi functions
    return name.startswith((".build.", ".probe.")) or (name.startswith((".lib", ".casadi-"))
                                                       and name.endswith(".tmp"))


def clean_stale(d: Path, lock_held: bool, now: float | None = None) -> list[str]:
    """Remove what killed builds left in cache folder ``d``; return the names removed.

    ``.build.*`` folders and the cache's temporary files (``.lib*.tmp``, ``.casadi-*.tmp``)
    are removed when
    ``lock_held`` (the caller holds the folder's lock: no build is running) or when older
    than :data:`STALE_SECONDS`; ``.probe.*`` files only when that old (they are made
    without the lock).  Entries of another user are left alone.
    """
    now = time.time() if now is None else now
    removed = []
    for entry in os.scandir(d):
        if not _stale(entry.name):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if _POSIX and st.st_uid not in _owners():
                continue
            old = now - st.st_mtime > STALE_SECONDS
            if not (old or (lock_held and not entry.name.startswith(".probe."))):
                continue
            if stat.S_ISDIR(st.st_mode):
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
        except OSError:
            continue  # removed meanwhile, or not ours to remove
        removed.append(entry.name)
    return removed
