"""What every subcommand of ``maglev-sym`` shares: exit statuses, the parser class that
shows defaults and exits 2 on bad usage, argument types, the registry's names."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..controllers import controllers
from ..references import REFERENCES

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_ARGS", "EXIT_STOPPED", "EXIT_INTERRUPTED",
           "HelpFormatter", "Parser", "prog_name", "add_command", "positive_float",
           "finite_float", "controller_names", "reference_names", "fail"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_ARGS, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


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


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # argparse's own: usage + message, exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_ARGS, f"{self.prog}: error: {message}\n")


def controller_names() -> list[str]:
    """The registered controllers, in C id order."""
    return list(controllers())


def reference_names() -> list[str]:
    """The registered references."""
    return list(REFERENCES)


def add_command(sub, name: str, text: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand whose one-line help is also its description."""
    return sub.add_parser(name, help=text, description=kwargs.pop("description", text), **kwargs)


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


def finite_float(text):
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v
