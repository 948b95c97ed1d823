"""``maglev-sym margins``: the gain, phase and delay margins, the sensitivity peak and the
noise-to-input gain of every registered controller's loop on every registered plant, and
the effect of one sample of delay (docs/MARGINS.md); the numbers are
:mod:`maglev_sym.analysis.margins`, the text :mod:`maglev_sym.reports.margins`."""

from __future__ import annotations

import argparse

from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
from .common import EXIT_OK, add_argument, add_command, fail

__all__ = ["NAME", "HELP", "add_parser", "add_arguments", "run"]

NAME = "margins"
HELP = ("margins, sensitivity peak and noise gain of every linearised loop, and one sample "
        "of delay -> docs/MARGINS.md")


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``maglev-sym margins``."""
    add_argument(ap, "--out", holds="output file", default="docs/MARGINS.md",
                 help="output document (its folder must exist)")
    return ap


def add_parser(sub):
    """Add ``margins`` to the subcommands ``sub``."""
    p = add_arguments(add_command(sub, NAME, HELP))
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    """Linearise every loop, run the delay simulations, write the document."""
    from ..analysis.margins import run_all
    from ..reports.margins import document

    try:
        out = check_output_path(args.out, what="--out", suffixes=(".md",))
    except OutputPathError as exc:
        return fail(NAME, exc)
    study = run_all()
    print(f"wrote {atomic_write_text(out, document(study))} ({study.elapsed['total']:.1f} s)")
    return EXIT_OK
