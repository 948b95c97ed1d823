"""``maglev-sym bench``: the benchmarks of a source checkout (``benchmarks/run.py``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from .common import EXIT_BAD_ARGS, add_command, prog_name

__all__ = ["NAME", "HELP", "add_parser", "run", "bench_script"]

NAME = "bench"
HELP = ("benchmarks of the generated C (benchmarks/run.py of a source checkout; writes "
        "docs/BENCHMARKS.md)")


def bench_script() -> Path:
    """``benchmarks/run.py`` of the source checkout this package is imported from."""
    return Path(__file__).resolve().parents[2] / "benchmarks" / "run.py"


def add_parser(sub):
    """Add ``bench`` to the subcommands ``sub`` (its unknown options go to the script)."""
    b = add_command(sub, NAME, HELP, epilog="Other options are passed to benchmarks/run.py (see its --help: "
                           "--reps, --no-callgrind, ...).")
    b.add_argument("--out", holds="output file", default=None,
                   help="report to write (default: docs/BENCHMARKS.md of the checkout)")
    b.add_argument("--quick", action="store_true", help="development: fewer repetitions")
    b.set_defaults(run=run, passes_extra=True)
    return b


def run(args, extra=()) -> int:
    """Run the script with the options of ``args`` and ``extra``; return its status."""
    script = bench_script()
    if not script.is_file():
        print(f"{prog_name()} bench: error: the benchmarks are not installed with the package; "
              f"run it from a source checkout (no {script})", file=sys.stderr)
        return EXIT_BAD_ARGS
    if args.out is not None:  # before the benchmarks run (minutes)
        from ..files.atomic_io import OutputPathError, check_output_path

        try:
            check_output_path(args.out, what="--out", suffixes=(".md",))
        except OutputPathError as exc:
            print(f"{prog_name()} bench: error: {exc}", file=sys.stderr)
            return EXIT_BAD_ARGS
    argv = [sys.executable, str(script)] + (["--out", args.out] if args.out is not None else []) + (
        ["--quick"] if args.quick else []) + list(extra)
    return subprocess.call(argv)
