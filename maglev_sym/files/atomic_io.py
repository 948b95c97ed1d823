"""Writing files so that nothing is lost: temporary name in the target folder, then rename.

Every file the project writes (CSV, JSON, figures, reports, generated C, cache) goes
through :func:`atomic_writer` or one of its shorthands.  A reader sees either the old
file or the complete new one, never a truncated file; a failed or interrupted write
leaves the old file untouched and no temporary behind.  Concurrent writers to one path
cannot corrupt it (each writes its own uniquely named temporary; the last rename wins).

:func:`check_output_path` validates an output path *before* a long run, so that a run
is not lost to a typo, a read-only folder or an unsupported extension.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["OutputPathError", "atomic_writer", "atomic_write_text", "atomic_write_bytes",
           "atomic_savefig", "check_output_path"]


class OutputPathError(ValueError):
    """An output path that cannot be written (checked before the run)."""


@contextlib.contextmanager
def atomic_writer(path: str | Path, mode: str = "w", *, encoding: str | None = "utf-8",
                  newline: str | None = "\n", file_mode: int = 0o644):
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    Parameters
    ----------
    path : str or Path
        Final file name.  Its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding, newline : str, optional
        Text mode only (default UTF-8, ``\\n`` line ends: byte-identical on every OS).
    file_mode : int
        Permissions of the final file (``mkstemp`` would leave 0600).

    Yields
    ------
    file object
        Write to it; the rename happens when the ``with`` block exits normally.
        On an exception (including ``KeyboardInterrupt``) the temporary is removed
        and ``path`` keeps its old content.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if mode == "w":
            fh = os.fdopen(fd, mode, encoding=encoding, newline=newline)
        else:
            fh = os.fdopen(fd, mode)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())  # the data is on disk before the name points to it
        os.chmod(tmp, file_mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) atomically to ``path``; return ``path``."""
    with atomic_writer(path, "w") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` atomically to ``path``; return ``path``."""
    with atomic_writer(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_savefig(fig, path: str | Path, **savefig_kwargs) -> Path:
    """``fig.savefig`` to a temporary file beside ``path``, then rename.

    The format comes from the suffix of ``path`` (checked first), not from the
    temporary's name.
    """
    path = Path(path)
    fmt = savefig_kwargs.pop("format", None) or path.suffix.lstrip(".").lower()
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise OutputPathError(
            f"figure {str(path)!r}: unsupported format {fmt!r}; use one of "
            f"{', '.join(sorted(supported))}")
    with atomic_writer(path, "wb") as fh:
        fig.savefig(fh, format=fmt, **savefig_kwargs)
    return path


def check_output_path(path: str | Path, *, what: str = "output",
                      suffixes: tuple[str, ...] | None = None, create_parent: bool = False
                      ) -> Path:
    """Check, before a long run, that ``path`` can be written; return it as a Path.

    Parameters
    ----------
    path : str or Path
        The intended output file.
    what : str
        What the file is, for the message (``"--csv"``, ``"sweep output"``...).
    suffixes : tuple of str, optional
        Allowed extensions (lower case, with the dot); None = any.
    create_parent : bool
        Create a missing parent folder instead of refusing.

    Raises
    ------
    OutputPathError
        Empty name, an existing directory, a disallowed extension, a missing parent
        folder (unless ``create_parent``), or a folder this process cannot write.
    """
    if path is None or str(path) == "":
        raise OutputPathError(f"{what}: empty file name")
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"{what}: {str(p)!r} is a directory, not a file")
    if p.exists() and not p.is_file():  # a device or pipe: renaming over it would replace it
        raise OutputPathError(f"{what}: {str(p)!r} is not a regular file")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise OutputPathError(f"{what}: {str(p)!r} has extension {p.suffix or '(none)'!r}; "
                              f"supported: {', '.join(suffixes)}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        if not create_parent:
            raise OutputPathError(f"{what}: folder {str(parent)!r} does not exist")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputPathError(f"{what}: cannot create folder {str(parent)!r}: "
                                  f"{exc.strerror}") from None
    if not parent.is_dir():
        raise OutputPathError(f"{what}: {str(parent)!r} is not a folder")
    # the one reliable test of writability (ACLs, read-only mounts, /dev/full...):
    # create and remove a temporary where the real file will go
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{p.name}.", suffix=".check")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputPathError(f"{what}: cannot write in folder {str(parent)!r}: "
                              f"{exc.strerror}") from None
    return p
