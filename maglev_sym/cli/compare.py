"""``maglev-sym compare``: every registered controller compared (docs/CONTROLLERS.md and
figures/compare_*.png); the runs are :mod:`maglev_sym.analysis.compare`, the text and
figures :mod:`maglev_sym.reports.compare`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
from .common import EXIT_OK, add_argument, add_command, fail, nonnegative_int, output_folder, positive_int

__all__ = ["NAME", "HELP", "add_parser", "add_arguments", "check_outputs", "write", "run"]

NAME = "compare"
HELP = ("every registered controller compared -> docs/CONTROLLERS.md and figures/compare_*.png "
        "(run by make demo)")


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of the comparison (``maglev-sym compare``)."""
    from ..analysis import compare as C

    add_argument(ap, "--docs", holds="output file", default="docs/CONTROLLERS.md",
                    help="output document (its folder must exist)")
    add_argument(ap, "--figures", holds="output folder", default="figures",
                    help="output folder of the figures (created if the folder it is in exists)")
    ap.add_argument("--random", type=nonnegative_int, default=C.N_RANDOM,
                    help="number of random model-error combinations (0: none)")
    ap.add_argument("--full", action="store_true",
                    help=f"region of attraction on the {C.ROA_GRID_FULL[0]} x {C.ROA_GRID_FULL[1]} "
                         f"grid of make sweeps (default: {C.ROA_GRID[0]} x {C.ROA_GRID[1]})")
    ap.add_argument("--workers", type=positive_int, default=None,
                    help="threads (default: all cores); results do not depend on it")
    return ap


def check_outputs(docs, figures) -> tuple[Path, Path]:
    """The output paths, checked before any run (OutputPathError); the figures' folder is
    created if the folder it is in exists."""
    from ..reports.compare_figures import FIGURES

    docs = check_output_path(docs, what="--docs", suffixes=(".md",))
    fig_dir = output_folder(figures, "--figures")
    for name in FIGURES:
        check_output_path(fig_dir / name, what="--figures")
    return docs, fig_dir


def write(docs, figures, n_random: int | None = None, full: bool = False,
          workers: int | None = None, progress=print) -> list[Path]:
    """Run the comparison; write the document and the figures; return their paths
    (``n_random`` None: :data:`maglev_sym.analysis.compare.N_RANDOM`)."""
    from ..analysis import compare as C
    from ..reports.compare import document
    from ..reports.compare_figures import figures as draw

    docs, fig_dir = check_outputs(docs, figures)
    n_random = C.N_RANDOM if n_random is None else n_random
    c = C.run_all(n_random, C.ROA_GRID_FULL if full else C.ROA_GRID, workers, progress)
    paths = draw(c, fig_dir)
    paths.append(atomic_write_text(docs, document(c)))
    progress(f"wrote {', '.join(map(str, paths))} ({c.elapsed['total']:.1f} s)")
    return paths


def add_parser(sub):
    """Add ``compare`` to the subcommands ``sub``."""
    p = add_arguments(add_command(sub, NAME, HELP))
    p.set_defaults(run=run)
    return p


def run(args) -> int:
    """Run the comparison; write the document and the figures."""
    if args.random < 0:
        return fail(NAME, f"--random must be >= 0, got {args.random}")
    if args.workers is not None and args.workers < 1:
        return fail(NAME, f"--workers must be >= 1, got {args.workers}")
    try:
        write(args.docs, args.figures, args.random, args.full, args.workers)
    except OutputPathError as exc:
        return fail(NAME, exc)
    return EXIT_OK
