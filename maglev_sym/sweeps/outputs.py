"""Where a sweep's results go: output paths checked before the run, a fallback after it.

:func:`output_paths` refuses, before anything is simulated, an output that could not
be written or would be lost: an unsupported extension (``.parquet`` without pyarrow is
refused, never silently written as CSV), a sidecar that would replace the table, a
folder that cannot be written.  :func:`write_or_fallback` writes the results and, if
that still fails after the run (disk full, folder removed...), writes them to a unique
name in the temporary folder instead of losing them.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from ..files.atomic_io import check_output_path
from .tables import check_table_suffix

__all__ = ["output_paths", "write_or_fallback", "fallback_path"]


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)  # hard links
    except OSError:
        return False


def output_paths(out, json_path=None, *, create: bool = True,
                 names: tuple[str, str] = ("--out", "--json")) -> tuple[Path, Path]:
    """Check the table and sidecar paths of a sweep before it runs; return them.

    Parameters
    ----------
    out : str or Path
        The run table: ``.csv``, or ``.parquet`` (needs pyarrow).
    json_path : str or Path, optional
        The JSON sidecar (default: ``out`` with ``.json``); must end in ``.json``.
    create : bool
        Create a missing parent folder (a dry run passes False: it only checks).
    names : (str, str)
        How the two paths are called in messages.

    Raises
    ------
    ValueError
        An unsupported extension, the sidecar equal to the table, a directory, a
        folder that does not exist (with ``create=False``) or cannot be written.
    """
    if out is None or str(out) == "":
        raise ValueError(f"{names[0]}: empty file name")
    out = Path(out)
    check_table_suffix(out, names[0])
    if json_path is not None and str(json_path) == "":
        raise ValueError(f"{names[1]}: empty file name")
    js = Path(json_path) if json_path else out.with_suffix(".json")
    if js.suffix.lower() != ".json":
        raise ValueError(f"{names[1]} {str(js)!r}: the sidecar must have the extension .json")
    if _same_file(out, js):
        raise ValueError(f"{names[1]} {str(js)!r} is the same file as {names[0]} {str(out)!r}: "
                         "the sidecar would replace the table")
    for p, what in ((out, names[0]), (js, names[1])):
        if create or p.parent.exists():
            check_output_path(p, what=what, create_parent=create)
    return out, js


def fallback_path(out: Path) -> Path:
    """A new, unique ``.csv`` name in the temporary folder for the results meant for ``out``."""
    stamp = time.strftime("%Y%m%dT%H%M%S")
    fd, name = tempfile.mkstemp(prefix=f"maglev-sweep-{Path(out).stem}-{stamp}-", suffix=".csv",
                                dir=tempfile.gettempdir())
    os.close(fd)
    return Path(name)


def write_or_fallback(result, out: Path, json_path: Path):
    """Write ``result`` to ``out`` and ``json_path``; if that fails, to the temporary folder.

    Returns
    -------
    (table path, json path, error)
        ``error`` is None if the files are where they were asked for; otherwise the
        message of the failure, and the paths are the fallback's (a CSV and its
        sidecar in :func:`tempfile.gettempdir`).

    Raises
    ------
    OSError
        The fallback could not be written either (the message names both failures).
    """
    try:
        table, js = result.write(out, json_path)
        return table, js, None
    except Exception as exc:  # noqa: BLE001 - whatever it was, keep the results
        error = f"cannot write {out} / {json_path}: {type(exc).__name__}: {exc}"
    fb = fallback_path(out)
    try:
        table, js = result.write(fb, fb.with_suffix(".json"))
    except Exception as exc2:  # noqa: BLE001
        raise OSError(f"{error}; and the fallback {fb} failed too: {exc2}") from None
    return table, js, error
