"""``maglev-sym codegen``: generate the C library from the derivation."""

from __future__ import annotations

from .common import EXIT_OK, add_command

__all__ = ["add_parser", "run"]


def add_parser(sub):
    """Add ``codegen`` to the subcommands ``sub``."""
    g = add_command(sub, "codegen", "generate the C library from the derivation")
    g.add_argument("--out", default="generated", help="output folder")
    g.set_defaults(run=run)
    return g


def run(args) -> int:
    """Generate into ``args.out``; print every file written."""
    from ..codegen import generate  # SymPy and CasADi: loaded when the command runs

    for path in generate(args.out):
        print(f"wrote {path}")
    return EXIT_OK
