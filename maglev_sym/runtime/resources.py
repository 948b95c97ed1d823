"""Where the generated C, its manifests and a prebuilt library are found.

Three places can hold ``generated/`` (the C sources, headers and manifests), searched in
this order by :func:`generated_dir`:

1. ``$MAGLEV_SYM_GENERATED`` (when set, it is used as is);
2. ``generated/`` of the source checkout this package runs from (an editable install or
   ``PYTHONPATH`` on a clone): the folder beside ``maglev_sym/``, next to ``pyproject.toml``;
3. the copy packaged in an installed wheel, ``maglev_sym/_data/generated/``.

A wheel also carries the shared libraries compiled from that copy at wheel build time,
in ``maglev_sym/_data/lib/`` with an ``index.json`` that records, for each library, its
file's SHA-256 and the SHA-256 of the sources and headers it was compiled from.
:func:`find_prebuilt` returns a prebuilt library only if the sources' hash equals the hash
of the sources in use, so a library never runs with manifests or sources it was not built
from, and only if the file's hash equals the recorded one (a damaged or replaced file is
refused with one line, :class:`~maglev_sym.runtime.cache_trust.UntrustedCacheError`).

This module uses the standard library only (the wheel build hook imports it).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
from pathlib import Path

from .cache_trust import UntrustedCacheError, file_sha256
from .library_errors import MissingSourcesError

__all__ = ["PACKAGE_DIR", "checkout_generated_dir", "packaged_generated_dir", "prebuilt_dir",
           "generated_dir", "sources_digest", "looks_like_library", "find_prebuilt",
           "verified_prebuilt",
           "manifest_stems", "default_stem", "default_cache_dir", "PREBUILT_INDEX"]

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # maglev_sym/ (this file: runtime/)
#: name of the prebuilt libraries' index in :func:`prebuilt_dir`
PREBUILT_INDEX = "index.json"

# first bytes of the shared-library formats a host loader accepts: ELF, Mach-O (32/64 bit,
# both byte orders, universal), PE
_MAGIC = (b"\x7fELF", b"\xfe\xed\xfa\xce", b"\xce\xfa\xed\xfe", b"\xfe\xed\xfa\xcf",
          b"\xcf\xfa\xed\xfe", b"\xca\xfe\xba\xbe", b"MZ")


def checkout_generated_dir() -> Path:
    """``generated/`` of the source checkout that holds this package (may not exist)."""
    return PACKAGE_DIR.parent / "generated"


def packaged_generated_dir() -> Path:
    """The copy of ``generated/`` inside an installed wheel (absent in a checkout)."""
    return PACKAGE_DIR / "_data" / "generated"


def prebuilt_dir() -> Path:
    """Folder of the libraries compiled at wheel build time (absent in a checkout)."""
    return PACKAGE_DIR / "_data" / "lib"


def _is_checkout(g: Path) -> bool:
    return (g / "manifest.json").is_file() and (g.parent / "pyproject.toml").is_file()


def generated_dir() -> Path:
    """The ``generated/`` folder to use: ``$MAGLEV_SYM_GENERATED``, the checkout's, the wheel's.

    Read at each call (an environment change takes effect at once).  When none exists the
    checkout's path is returned, so that the caller's "missing C sources" error names it.
    """
    env = os.environ.get("MAGLEV_SYM_GENERATED")
    if env:
        return Path(env)
    checkout = checkout_generated_dir()
    if _is_checkout(checkout):
        return checkout
    packaged = packaged_generated_dir()
    if (packaged / "manifest.json").is_file():
        return packaged
    return checkout


def sources_digest(paths: list[Path]) -> str:
    """SHA-256 (hex) of the contents of ``paths``, in order, each prefixed by its file name.

    Parameters
    ----------
    paths : list of Path
        Sources and headers of one library.

    Returns
    -------
    str
        64 hex digits; equal for byte-identical files of the same names in any folder.
    """
    h = hashlib.sha256()
    for p in paths:
        data = Path(p).read_bytes()
        h.update(f"{Path(p).name}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def looks_like_library(path: Path) -> bool:
    """True if ``path`` is a non-empty file starting with a shared-library header.

    A first check of a compiler's output only: what is loaded is checked by its SHA-256
    (:mod:`maglev_sym.runtime.cache_trust`, :func:`find_prebuilt`).
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError:
        return False
    return any(head.startswith(m) for m in _MAGIC)


def find_prebuilt(tag: str, digest: str, lib_dir: Path | None = None) -> Path | None:
    """The prebuilt library ``tag`` compiled from sources whose digest is ``digest``.

    Parameters
    ----------
    tag : str
        Library stem: ``maglev``, ``maglev_f32``, ``ball``...
    digest : str
        :func:`sources_digest` of the sources and headers in use.
    lib_dir : Path, optional
        Folder with ``index.json`` (default :func:`prebuilt_dir`).

    Returns
    -------
    Path or None
        None when there is no index, no entry for ``tag`` or the digest differs.

    Raises
    ------
    UntrustedCacheError
        A ``ValueError``: the index is not a JSON object of entries, the entry for ``tag``
        has the digest but no valid file name or SHA-256, or its file's SHA-256 differs
        from the recorded one (damaged or replaced).
    """
    found = verified_prebuilt(tag, digest, lib_dir)
    return None if found is None else found[0]


def _bad_index(index: Path, why: str) -> UntrustedCacheError:
    return UntrustedCacheError(f"maglev_sym: refusing the prebuilt library index {index}: "
                               f"{why}; reinstall the maglev_sym wheel")


def _index_entry(index_path: Path, tag: str) -> dict | None:
    try:
        text = index_path.read_text()
    except FileNotFoundError:
        return None
    except OSError as err:
        raise _bad_index(index_path, f"cannot be read ({err.strerror or err})") from None
    try:
        index = json.loads(text)
    except ValueError as err:
        raise _bad_index(index_path, f"not JSON ({err})") from None
    libs = index.get("libraries") if isinstance(index, dict) else None
    if not isinstance(libs, dict):
        raise _bad_index(index_path, 'expected {"libraries": {tag: entry}}, got '
                         f"{type(index).__name__ if libs is None else type(libs).__name__}")
    entry = libs.get(tag)
    if entry is not None and not isinstance(entry, dict):
        raise _bad_index(index_path, f"the entry {tag!r} is a {type(entry).__name__}, "
                         "not an object")
    return entry


def verified_prebuilt(tag: str, digest: str, lib_dir: Path | None = None
                      ) -> tuple[Path, tuple] | None:
    """:func:`find_prebuilt` with the library's stat signature when it was hashed (see
    :func:`maglev_sym.runtime.cache_trust.unchanged`): ``(path, signature)`` or None."""
    d = Path(lib_dir) if lib_dir is not None else prebuilt_dir()
    index_path = d / PREBUILT_INDEX
    entry = _index_entry(index_path, tag)
    if entry is None or entry.get("sources_sha256") != digest:
        return None
    name, want = entry.get("file"), entry.get("sha256")
    if not isinstance(name, str) or not name or Path(name).name != name:
        raise _bad_index(index_path, f"the entry {tag!r} names no file of {d} ({name!r})")
    if not isinstance(want, str) or len(want) != 64:
        raise _bad_index(index_path, f"the entry {tag!r} records no SHA-256 of its file")
    path = d / name
    try:
        got, sig = file_sha256(path)
    except OSError as err:
        raise _bad_index(index_path, f"its library {path} cannot be read "
                         f"({err.strerror or err})") from None
    if got != want:
        raise _bad_index(index_path, f"its library {path} does not match its recorded "
                         "SHA-256 (damaged or replaced)")
    return path, sig


def manifest_stems(g: Path) -> list[str]:
    """File stems (``maglev``, ``ball``) of the plants whose manifests are in ``g``.

    The stem is the C prefix without its trailing underscore (``Plant.file_stem``).
    """
    stems = []
    for m in sorted(Path(g).glob("manifest*.json")):
        prefix = json.loads(m.read_text())["prefix"]
        stems.append(prefix[:-1])
    return stems


def default_stem(g: Path) -> str:
    """The file stem of the default plant: the prefix of ``g/manifest.json`` (the default
    plant's manifest has no suffix; the others are ``manifest_<plant>.json``)."""
    m = Path(g) / "manifest.json"
    if not m.is_file():
        raise MissingSourcesError(errno.ENOENT, f"{m} is missing: in a source checkout run `make codegen`; "
                                "otherwise install the maglev_sym wheel (it carries "
                                "generated/) or point $MAGLEV_SYM_GENERATED at a generated/ "
                                "folder")
    return json.loads(m.read_text())["prefix"][:-1]


def default_cache_dir() -> Path:
    """Build cache: ``$MAGLEV_SYM_BUILD_DIR``, else the user cache folder (``platformdirs``).

    On Linux the user cache folder is ``$XDG_CACHE_HOME/maglev_sym`` (``~/.cache/maglev_sym``).
    Nothing is created here.
    """
    env = os.environ.get("MAGLEV_SYM_BUILD_DIR")
    if env:
        return Path(env)
    try:
        import platformdirs
    except ImportError:  # a runtime dependency; tolerate its absence in a bare build env
        return Path.home() / ".cache" / "maglev_sym"
    return Path(platformdirs.user_cache_dir("maglev_sym", appauthor=False))
