"""``maglev-sym check-paper``: the printed equations compared with the derivation."""

from __future__ import annotations

from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
from .common import EXIT_OK, add_command, fail

__all__ = ["add_parser", "run"]


def add_parser(sub):
    """Add ``check-paper`` to the subcommands ``sub``."""
    c = add_command(sub, "check-paper", "compare the printed equations with the derivation")
    c.add_argument("--write", default="docs/paper-check.md",
                   help="Markdown report to write ('' to skip)")
    c.set_defaults(run=run)
    return c


def run(args) -> int:
    """Print the table of checks; write the Markdown report unless ``--write ''``."""
    from ..paper.check import run_checks  # the derivation
    from ..paper.check_report import report_markdown, report_table

    if args.write:
        try:
            check_output_path(args.write, what="--write", create_parent=True)
        except OutputPathError as exc:
            return fail("check-paper", exc)
    results = run_checks()
    print(report_table(results))
    if args.write:
        atomic_write_text(args.write, report_markdown(results))
        print(f"wrote {args.write}")
    return EXIT_OK
