"""``maglev-sym codegen``: generate the C library from the derivation."""

from __future__ import annotations

from .common import EXIT_OK, add_command, fail, output_folder

__all__ = ["NAME", "HELP", "add_parser", "run"]

NAME, HELP = "codegen", "generate the C library from the derivation"


def add_parser(sub):
    """Add ``codegen`` to the subcommands ``sub``."""
    g = add_command(sub, NAME, HELP)
    g.add_argument("--out", holds="output folder", default="generated",
                   help="output folder (created if the folder it is in exists)")
    g.set_defaults(run=run)
    return g


def run(args) -> int:
    """Generate into ``args.out``; print every file written."""
    try:  # an extra of the package: the runtime (simulate, sweeps) never needs it
        import casadi  # noqa: F401
    except ImportError:
        return fail(NAME, "code generation needs CasADi, which is not installed: "
                          "pip install 'maglev_sym[codegen]'")
    from ..codegen import generate  # SymPy and CasADi: loaded when the command runs
    from ..files.atomic_io import OutputPathError

    try:
        out = output_folder(args.out, "--out")
    except OutputPathError as exc:
        return fail(NAME, exc)
    for path in generate(out):
        print(f"wrote {path}")
    return EXIT_OK
