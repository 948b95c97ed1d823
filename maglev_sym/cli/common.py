"""What every subcommand of ``maglev-sym`` shares: exit statuses, the parser class that
shows defaults and exits 2 on bad usage, argument types, the registry's names, the
package version.

Nothing here imports SymPy or CasADi at module level (the registries are loaded when a
subcommand's parser asks for their names), so ``--help`` and ``--version`` start at once.
"""

from __future__ import annotations

import argparse
import ast
import math
import os
import sys
from pathlib import Path

from ..files.atomic_io import OutputPathError

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_ARGS", "EXIT_STOPPED", "EXIT_INTERRUPTED",
           "EXIT_PIPE", "HOLDS", "HelpFormatter", "Parser", "prog_name", "add_command",
           "add_argument", "positive_float",
           "finite_float", "positive_int", "nonnegative_int", "controller_names",
           "reference_names", "message_of", "fail", "package_version", "output_folder", "output_folders"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_ARGS, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: the standard output was closed by its reader (``| head``): 128 + SIGPIPE, the status a
#: shell reports for a C tool killed by SIGPIPE at the same point
EXIT_PIPE = 141


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps description layout and appends ``(default: X)`` to options that have one.

    Options whose help already states their default, and options defaulting to None or
    False (flags), are left alone.
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if ("default" in text or action.default in (None, False, argparse.SUPPRESS)
                or not action.option_strings):
            return text
        return text + " (default: %(default)s)"


def prog_name() -> str:
    """``maglev-sym`` when run as the console script, else ``python -m maglev_sym``."""
    return "maglev-sym" if Path(sys.argv[0]).name.startswith("maglev-sym") else \
        "python -m maglev_sym"


#: what an option without a type or choices holds: every such option declares one
#: (``add_argument(..., holds=...)``), and tests/test_cli_attacks.py attacks it by kind
HOLDS = ("output file", "output folder", "input file", "names", "assignment", "address")


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def add_argument(self, *args, holds: str | None = None, **kwargs):
        """argparse's, and ``holds``: what the option's text is (one of :data:`HOLDS`)."""
        return _declared(super().add_argument(*args, **kwargs), holds)

    def error(self, message):
        """A usage error: one line naming the input, exit 2 (argparse's own prints the
        whole usage block first, which buries the line that matters; --help has it)."""
        text = " ".join(str(message).split())
        self.exit(EXIT_BAD_ARGS, f"{self.prog}: error: {text} (see {self.prog} --help)\n")


def add_argument(parser: argparse.ArgumentParser, *args, holds: str | None = None, **kwargs):
    """``parser.add_argument`` with ``holds`` (see :data:`HOLDS`) on any ArgumentParser
    (the public ``add_arguments`` of a report may be given a plain one)."""
    return _declared(argparse.ArgumentParser.add_argument(parser, *args, **kwargs), holds)


def _declared(action, holds):
    if holds is not None and holds not in HOLDS:
        raise ValueError(f"holds must be one of {HOLDS}, got {holds!r}")
    action.holds = holds
    return action


def controller_names() -> list[str]:
    """The registered controllers, in C id order (loads the registry: SymPy)."""
    from ..controllers import controllers

    return list(controllers())


def reference_names() -> list[str]:
    """The registered references (loads the registry: SymPy)."""
    from ..references import REFERENCES

    return list(REFERENCES)


def package_version() -> str:
    """The version declared in ``maglev_sym/spec/version.py``, read from that file.

    Importing it would run ``maglev_sym/spec/__init__.py``, which loads SymPy; the file
    is one literal assignment, read here as the build backend reads it.
    """
    path = Path(__file__).resolve().parents[1] / "spec" / "version.py"
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets):
            return str(ast.literal_eval(node.value))
    raise RuntimeError(f"no __version__ assignment in {path}")


def add_command(sub, name: str, text: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand whose one-line help is also its description."""
    return sub.add_parser(name, help=text, description=kwargs.pop("description", text), **kwargs)


def message_of(exc) -> str:
    """An exception's message (an OSError's without its ``[Errno N]`` prefix); any other
    object as ``str``."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc)


def fail(command: str, message) -> int:
    """Print ``<prog> <command>: error: <message>`` on stderr; return :data:`EXIT_BAD_ARGS`."""
    print(f"{prog_name()} {command}: error: {message}", file=sys.stderr)
    return EXIT_BAD_ARGS


def positive_float(text):
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def positive_int(text):
    """argparse type: an integer >= 1 (workers, chunk sizes)."""
    return _int_at_least(text, 1)


def nonnegative_int(text):
    """argparse type: an integer >= 0 (counts)."""
    return _int_at_least(text, 0)


def _int_at_least(text, low: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < low:
        raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
    return v


def finite_float(text):
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def output_folder(path, what: str) -> Path:
    """The output folder ``path`` of option ``what``, created if missing, as ``mkdir`` does
    (without ``-p``): the folder it is in must exist.

    Raises
    ------
    OutputPathError
        A missing parent folder, or a path that is not a folder or cannot be created.
    """
    return output_folders((path, what))[0]


def output_folders(*folders) -> list[Path]:
    """Every ``(path, option)`` of ``folders`` checked as :func:`output_folder` checks one,
    then the missing ones created: a bad second folder leaves no first folder behind."""
    checked = [_checked_folder(path, what) for path, what in folders]
    for (p, what), _ in zip(checked, folders):
        if p.is_dir():
            continue
        try:
            p.mkdir()
        except FileExistsError:  # made meanwhile by another process
            if not p.is_dir():
                raise OutputPathError(f"{what}: {str(p)!r} is not a folder") from None
        except OSError as exc:
            raise OutputPathError(f"{what}: cannot create folder {str(p)!r}: "
                                  f"{exc.strerror or exc}") from None
    return [p for p, _ in checked]


def _checked_folder(path, what: str) -> tuple[Path, str]:
    """``(Path(path), what)`` if ``path`` is a writable folder or can be made by ``mkdir``."""
    if path is None or str(path) == "":
        raise OutputPathError(f"{what}: empty folder name")
    p = Path(path)
    if p.is_dir():
        if not os.access(p, os.W_OK | os.X_OK):  # refused now, not after minutes of work
            raise OutputPathError(f"{what}: folder {str(p)!r} is not writable")
        return p, what
    if p.exists():
        raise OutputPathError(f"{what}: {str(p)!r} is not a folder")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise OutputPathError(f"{what}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{what}: cannot create folder {str(p)!r}: folder "
                              f"{str(parent)!r} is not writable")
    return p, what
