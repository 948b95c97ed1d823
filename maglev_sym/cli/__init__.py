"""Command line: ``maglev-sym`` (or ``python -m maglev_sym``), one subcommand per job.

Subcommands: codegen, check-paper, simulate, tune-omega, sweep, sweeps (the sweeps
report), compare (the controller comparison), margins (the margins of the linearised
loops), identify (parameters from a rig record),
embedded (report | pil | static-analysis | sanitize | fuzz | cross), bench (the
benchmarks of a source checkout), demo.

Exit status of ``simulate``: 0 the run completed; 3 it stopped early because the
trajectory left the admissible set (reason and time on stderr); 2 bad arguments or an
output that cannot be written; 130 interrupted by Ctrl-C (SIGINT), 143 by SIGTERM (any
subcommand: the same clean stop, 128 + the signal); 141 (any subcommand) the reader of
the standard output closed it (``| head``), nothing printed.
"""

from __future__ import annotations

import signal
import sys

from ..files.signals import exit_status, signal_name, signal_of, terminate_as_interrupt
from ..runtime.library_errors import LibraryUnavailableError
from . import (
    bench,
    check_paper,
    codegen,
    compare,
    demo,
    embedded,
    identify,
    margins,
    simulate,
    sweep,
    sweeps,
    tune_omega,
)
from .common import EXIT_BAD_ARGS, EXIT_PIPE, Parser, message_of, package_version, prog_name

__all__ = ["main", "build_parser", "COMMANDS"]

#: the subcommand modules, in the order of ``--help``: each has ``NAME``, ``HELP`` (its
#: one-line help) and ``add_parser(sub)``, which sets the parser's ``run`` (its handler,
#: ``run(args) -> exit status``); a module imports its implementation inside its functions
COMMANDS = (codegen, check_paper, simulate, tune_omega, sweep, sweeps, compare, margins,
            identify, embedded, bench, demo)


def build_parser(command: str | None = None) -> Parser:
    """The ``maglev-sym`` argument parser.

    Parameters
    ----------
    command : str, optional
        None: every subcommand of :data:`COMMANDS` with all its options.  A subcommand's
        name: that one with its options, the others by name and help only; any other
        string: every subcommand by name and help only (``--help``, ``--version``: their
        options list the registries, which load SymPy).
    """
    p = Parser(prog=prog_name(), description=__doc__.split("\n\n")[0],
               epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--version", action="version", version=f"maglev-sym {package_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser,
                           metavar="COMMAND")
    for c in COMMANDS:
        if command is None or command == c.NAME:
            c.add_parser(sub)
        else:
            sub.add_parser(c.NAME, help=c.HELP, add_help=False)
    return p


def _command_in(argv) -> str:
    """The subcommand named on the command line ('' if none: the top level has no option
    that takes a value, so it is the first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), "")


def main(argv=None) -> int:
    """Entry point of ``maglev-sym`` and ``python -m maglev_sym``; returns the exit status.

    With ``argv=None`` (the program's own command line) a Ctrl-C ends the process at
    once with status 130, and SIGTERM, handled alike, with 143; with an explicit ``argv``
    (a caller in Python, whose signal handlers are left alone) 130 is returned.
    A reader that closed the standard output (``maglev-sym ... | head -1``) ends it
    quietly with :data:`~maglev_sym.cli.common.EXIT_PIPE` (141).
    """
    if argv is not None:  # a caller in Python keeps its own signal handlers
        return _main(argv)
    with terminate_as_interrupt():  # SIGTERM stops a run as Ctrl-C does (exit 143)
        return _main(argv)


def _main(argv) -> int:
    command = "main"
    try:
        parser = build_parser(_command_in(sys.argv[1:] if argv is None else argv))
        args, extra = parser.parse_known_args(argv)
        command = args.command
        if getattr(args, "passes_extra", False):  # bench: the rest goes to its script
            return _flushed(args.run(args, extra))
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return _flushed(args.run(args))
    except SystemExit:  # argparse: --help, --version, a usage error
        if _flushed(0) == EXIT_PIPE:
            return EXIT_PIPE
        raise
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: one line, no traceback (files are
        # written atomically: an interrupted write has removed its temporary)
        how = "" if signal_of(exc) == signal.SIGINT else f" ({signal_name(signal_of(exc))})"
        print(f"{prog_name()}{'' if command == 'main' else ' ' + command}: interrupted{how}",
              file=sys.stderr)
        if argv is None:  # the program itself: exit now (see below)
            _exit_now(exit_status(exc))
        return exit_status(exc)
    except BrokenPipeError:
        if not _stdout_closed():  # another pipe (a child process, a socket): not ours
            raise
        return _quiet_stdout()
    except LibraryUnavailableError as exc:  # no compiler, no sources, a full disk: one line
        print(f"{prog_name()} {command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_ARGS


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (an OSError's: without its errno prefix)."""
    return " ".join(message_of(exc).split())


def _flushed(status: int) -> int:
    """``status``, after flushing the standard output: a reader that left shows here
    (:data:`EXIT_PIPE`), not as the interpreter's 'Exception ignored' at exit."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        return _quiet_stdout()
    except (AttributeError, ValueError):  # no stdout, or a closed file object
        pass
    return status


def _stdout_closed() -> bool:
    """Whether the standard output is a pipe whose reader has gone (POSIX ``poll``
    reports an error on its write end); True where that cannot be asked."""
    try:
        import select

        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poll.poll(0))
    except (AttributeError, OSError, ValueError):
        return True


def _quiet_stdout() -> int:
    """Point the standard output at the null device (what is still buffered goes
    nowhere, silently); return :data:`EXIT_PIPE`."""
    import os

    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)
    except (AttributeError, OSError, ValueError):
        pass
    return EXIT_PIPE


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
