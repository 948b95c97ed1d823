"""``maglev-sym check-paper``: the printed equations compared with the derivation.

It prints the table of checks; the Markdown report (``docs/paper-check.md`` of the
checkout is one) is written only where ``--out`` says.
"""

from __future__ import annotations

from .common import EXIT_OK, add_command, fail

__all__ = ["NAME", "HELP", "add_parser", "run"]

NAME, HELP = "check-paper", "compare the printed equations with the derivation"


def add_parser(sub):
    """Add ``check-paper`` to the subcommands ``sub``."""
    c = add_command(sub, NAME, HELP, description=f"{HELP}: print the table of checks; "
                    "with --out also write the Markdown report (the checkout's is "
                    "docs/paper-check.md)")
    c.add_argument("--out", "--write", holds="output file", dest="out", default=None,
                   metavar="FILE",
                   help="also write the Markdown report to FILE; its folder must exist "
                        "(--write: the old name; default: none, only printed)")
    c.set_defaults(run=run)
    return c


def run(args) -> int:
    """Print the table of checks; write the Markdown report to ``args.out`` if given."""
    from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
    from ..paper import check, check_report  # the derivation

    if args.out is not None:
        try:
            check_output_path(args.out, what="--out")
        except OutputPathError as exc:
            return fail(NAME, exc)
    results = check.run_checks()
    print(check_report.report_table(results))
    if args.out is not None:
        atomic_write_text(args.out, check_report.report_markdown(results))
        print(f"wrote {args.out}")
    return EXIT_OK
