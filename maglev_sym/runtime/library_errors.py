"""Why the compiled library cannot be had on this machine, as exceptions a user can act on.

Each is a :class:`LibraryUnavailableError`, whose message is one line naming what is
missing and what to do; the command line prints it as ``error: ...`` with exit status 2
(an environment to fix, not a bug to report).  Each also keeps the built-in class older
callers catch (RuntimeError, FileNotFoundError, OSError).
"""

from __future__ import annotations

import errno
import shutil
from pathlib import Path

__all__ = ["LibraryUnavailableError", "CompilerNotFoundError", "MissingSourcesError",
           "NoSpaceError", "no_space_error"]

#: the errno values of "the disk is full" (no space, quota exceeded)
NO_SPACE = {errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)}


class LibraryUnavailableError(RuntimeError):
    """The library can neither be found nor built here (one line: what and what to do)."""


class CompilerNotFoundError(LibraryUnavailableError):
    """No C compiler was found."""


class MissingSourcesError(FileNotFoundError, LibraryUnavailableError):
    """The generated C sources (or their manifest) are not in the generated folder."""


class NoSpaceError(OSError, LibraryUnavailableError):
    """The build cache's disk is full (or the user's quota is exhausted)."""


def no_space_error(folder: Path, what: str) -> NoSpaceError:
    """The one-line error for a build of ``what`` that ran out of space in ``folder``."""
    try:
        free = f"{shutil.disk_usage(folder).free / 1e6:.3g} MB free"
    except OSError:
        free = "free space unknown"
    return NoSpaceError(errno.ENOSPC, f"no space left on the device of the build cache "
                        f"{folder} to build {what} ({free}): free some space, or set "
                        "$MAGLEV_SYM_BUILD_DIR to a folder on another disk")
