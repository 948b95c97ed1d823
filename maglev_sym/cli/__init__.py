"""Command line: ``maglev-sym`` (or ``python -m maglev_sym``), one subcommand per job.

Subcommands: codegen, check-paper, simulate, tune-omega, sweep, sweeps (the sweeps
report), compare (the controller comparison), embedded (report | pil | static-analysis |
sanitize | fuzz | cross), bench (the benchmarks of a source checkout), demo.

Exit status of ``simulate``: 0 the run completed; 3 it stopped early because the
trajectory left the admissible set (reason and time on stderr); 2 bad arguments or an
output that cannot be written; 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import sys

from . import (
    bench,
    check_paper,
    codegen,
    compare,
    demo,
    embedded,
    simulate,
    sweep,
    sweeps,
    tune_omega,
)
from .common import EXIT_INTERRUPTED, Parser, prog_name

__all__ = ["main", "build_parser", "COMMANDS"]

#: the subcommand modules, in the order of ``--help``: each has ``add_parser(sub)``, which
#: sets the parser's ``run`` (its handler, ``run(args) -> exit status``)
COMMANDS = (codegen, check_paper, simulate, tune_omega, sweep, sweeps, compare, embedded,
            bench, demo)


def build_parser() -> Parser:
    """The ``maglev-sym`` argument parser (every subcommand of :data:`COMMANDS`)."""
    from ..spec.version import __version__

    p = Parser(prog=prog_name(), description=__doc__.split("\n\n")[0],
               epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--version", action="version", version=f"maglev-sym {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser,
                           metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv=None) -> int:
    """Entry point of ``maglev-sym`` and ``python -m maglev_sym``; returns the exit status.

    With ``argv=None`` (the program's own command line) a Ctrl-C ends the process at
    once with status 130; with an explicit ``argv`` (a caller in Python) 130 is returned.
    """
    command = "main"
    try:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        command = args.command
        if getattr(args, "passes_extra", False):  # bench: the rest goes to its script
            return args.run(args, extra)
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return args.run(args)
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback (files are written atomically)
        print(f"{prog_name()}{'' if command == 'main' else ' ' + command}: interrupted",
              file=sys.stderr)
        if argv is None:  # the program itself: exit now (see below)
            _exit_now(EXIT_INTERRUPTED)
        return EXIT_INTERRUPTED


def _exit_now(status: int) -> None:
    """Flush the standard streams and end the process with ``status`` at once.

    The interpreter's normal teardown of the imported SymPy/CasADi modules takes about
    a second, too long for a Ctrl-C (and an interrupted C run may still be going in a
    worker thread); nothing is lost: every output is written atomically, so an
    interrupted write has already removed its temporary file.
    """
    import os

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)
