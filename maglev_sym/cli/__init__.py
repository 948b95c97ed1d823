"""Command line: ``maglev-sym`` (or ``python -m maglev_sym``), one subcommand per job.

Subcommands: codegen, check-paper, simulate, tune-omega, sweep, sweeps (the sweeps
report), embedded (report | pil | static-analysis | sanitize | fuzz | cross), bench
(the benchmarks of a source checkout), demo.

Exit status of ``simulate``: 0 the run completed; 3 it stopped early because the
trajectory left the admissible set (reason and time on stderr); 2 bad arguments or an
output that cannot be written; 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import simulate as simulate_cli
from .simulate import finite_float, positive_float

__all__ = ["main"]

EXIT_OK, EXIT_BAD_ARGS, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 2, 3, 130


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


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # argparse's own: usage + message, exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_ARGS, f"{self.prog}: error: {message}\n")


def _controller_names() -> list[str]:
    from ..controllers import controllers

    return list(controllers())


def _reference_names() -> list[str]:
    from ..references import REFERENCES

    return list(REFERENCES)


def _add(sub, name: str, text: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand whose one-line help is also its description."""
    return sub.add_parser(name, help=text, description=kwargs.pop("description", text), **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The ``maglev-sym`` argument parser (every subcommand)."""
    from ..spec.version import __version__

    p = _Parser(prog=prog_name(), description=__doc__.split("\n\n")[0],
                epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--version", action="version", version=f"maglev-sym {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser,
                           metavar="COMMAND")

    g = _add(sub, "codegen", "generate the C library from the derivation")
    g.add_argument("--out", default="generated", help="output folder")

    c = _add(sub, "check-paper", "compare the printed equations with the derivation")
    c.add_argument("--write", default="docs/paper-check.md",
                   help="Markdown report to write ('' to skip)")

    simulate_cli.add_parser(sub)

    w = _add(sub, "tune-omega", "smallest bandwidth omega of the scaled nested controller "
             "that tracks a scenario")
    w.add_argument("--reference", choices=_reference_names(), default="bezier",
                   help="reference trajectory of x1")
    w.add_argument("--x0", nargs=3, type=finite_float, metavar=("X1", "X2", "X3"),
                   default=[-0.1, 0.0, 0.5], help="initial state: rad, rad/s, A")
    w.add_argument("--t-final", type=positive_float, default=10.0, help="horizon, s")
    w.add_argument("--u-max", type=positive_float, default=None,
                   help="voltage limit, V (default: none)")
    w.add_argument("--tol", type=positive_float, default=1e-3, help="final |e| required, rad")
    w.add_argument("--omega-max", type=positive_float, default=20.0,
                   help="largest bandwidth tried (dimensionless)")

    from . import sweep as sweep_cli

    sweep_cli.add_parser(sub)

    from ..reports.sweeps import add_arguments as sweeps_arguments

    sweeps_arguments(_add(sub, "sweeps", "the sweeps report: region of attraction, "
                          "robustness, sampled-data limits, throughput -> figures/sweep_*.png "
                          "and docs/SWEEPS.md (make sweeps; --full: make sweeps-full)"))

    e = _add(sub, "embedded", "embedded-grade checks of the generated C (exit 0 pass, 1 fail, "
             "2 bad usage or a missing tool)")
    e.add_argument("--build-dir", default=None,
                   help="folder for build artifacts (default: build/embedded of the checkout)")
    esub = e.add_subparsers(dest="embedded_command", required=True, parser_class=_Parser,
                            metavar="CHECK")
    r = _add(esub, "report", "run every check and write docs/EMBEDDED.md")
    r.add_argument("--out", default=None, help="output file (default: docs/EMBEDDED.md)")
    r.add_argument("--fuzz-seconds", type=float, default=20.0, help="fuzzing time, s")
    r = _add(esub, "pil", "processor-in-the-loop on QEMU (mps2-an386 / an385)")
    r.add_argument("--target", default="all", choices=["all", "cortex-m4f", "cortex-m3"],
                   help="board")
    _add(esub, "static-analysis", "cppcheck + MISRA, gcc -fanalyzer, clang-tidy")
    _add(esub, "sanitize", "ASan + UBSan test driver")
    r = _add(esub, "fuzz", "libFuzzer over the generated functions")
    r.add_argument("--seconds", type=float, default=30.0, help="fuzzing time, s")
    _add(esub, "cross", "cross-compile and print sizes")

    b = _add(sub, "bench", "benchmarks of the generated C (benchmarks/run.py of a source "
             "checkout; writes docs/BENCHMARKS.md)",
             epilog="Other options are passed to benchmarks/run.py (see its --help: --reps, "
                    "--no-callgrind, ...).")
    b.add_argument("--out", default=None,
                   help="report to write (default: docs/BENCHMARKS.md of the checkout)")
    b.add_argument("--quick", action="store_true", help="development: fewer repetitions")

    d = _add(sub, "demo", "paper check, all experiments, figures and reports")
    d.add_argument("--figures", default="figures", help="folder of the figures")
    d.add_argument("--docs", default="docs", help="folder of the Markdown reports")
    d.add_argument("--compare", choices=["quick", "full", "none"], default="quick",
                   help="the controller comparison (docs/CONTROLLERS.md): full = its "
                        "region of attraction on the make-sweeps grid, none = skip it")
    return p


def _cmd_codegen(args):
    from ..codegen import generate

    for path in generate(args.out):
        print(f"wrote {path}")
    return EXIT_OK


def _cmd_check_paper(args):
    from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
    from ..paper.check import report_markdown, report_table, run_checks

    if args.write:
        try:
            check_output_path(args.write, what="--write", create_parent=True)
        except OutputPathError as exc:
            print(f"{prog_name()} check-paper: error: {exc}", file=sys.stderr)
            return EXIT_BAD_ARGS
    results = run_checks()
    print(report_table(results))
    if args.write:
        atomic_write_text(args.write, report_markdown(results))
        print(f"wrote {args.write}")
    return EXIT_OK


def _cmd_simulate(args):
    return simulate_cli.run(args, f"{prog_name()}")


def _cmd_tune_omega(args):
    from ..analysis.tuning import smallest_omega

    try:
        ch = smallest_omega(args.reference, tuple(args.x0), t_final=args.t_final,
                            u_max=args.u_max, tol=args.tol, omega_max=args.omega_max)
    except ValueError as exc:
        print(f"{prog_name()} tune-omega: error: {exc}", file=sys.stderr)
        return EXIT_BAD_ARGS
    for w, status, err in ch.tried:
        print(f"  omega = {w:7.4f}: {status:14s} final |e| = {err:.3g} rad")
    if ch.omega is None:
        print(f"no omega <= {args.omega_max} tracks this scenario", file=sys.stderr)
        return EXIT_STOPPED
    m = ch.result.metrics
    print(f"smallest omega = {ch.omega:.4f}: max |u| = {m['max_abs_u']:.4g} V, "
          f"int u^2 = {m['energy']:.5g} V^2 s, final |e| = {m['final_error']:.3g} rad")
    return EXIT_OK


def _cmd_sweep(args):
    from . import sweep as sweep_cli

    return sweep_cli.run(args)


def _cmd_sweeps(args):
    from ..reports.sweeps import run

    return run(args)


def _cmd_embedded(args):
    from ..embedded import __main__ as embedded
    from ..embedded.toolchain import ToolMissingError

    handler = {"report": embedded.cmd_report, "pil": embedded.cmd_pil,
               "static-analysis": embedded.cmd_static, "sanitize": embedded.cmd_sanitize,
               "fuzz": embedded.cmd_fuzz, "cross": embedded.cmd_cross}[args.embedded_command]
    try:
        return handler(args)
    except ToolMissingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_ARGS


def bench_script() -> Path:
    """``benchmarks/run.py`` of the source checkout this package is imported from."""
    return Path(__file__).resolve().parent.parent / "benchmarks" / "run.py"


def _cmd_bench(args, extra):
    import subprocess

    script = bench_script()
    if not script.is_file():
        print(f"{prog_name()} bench: error: the benchmarks are not installed with the package; "
              f"run it from a source checkout (no {script})", file=sys.stderr)
        return EXIT_BAD_ARGS
    argv = [sys.executable, str(script)] + (["--out", args.out] if args.out else []) + (
        ["--quick"] if args.quick else []) + list(extra)
    return subprocess.call(argv)


def _cmd_demo(args):
    from ..files.atomic_io import OutputPathError
    from . import demo

    try:
        demo.run_demo(Path(args.figures), Path(args.docs),
                 compare={"quick": True, "full": "full", "none": False}[args.compare])
    except OutputPathError as exc:
        print(f"{prog_name()} demo: error: {exc}", file=sys.stderr)
        return EXIT_BAD_ARGS
    return EXIT_OK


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
        if command == "bench":
            return _cmd_bench(args, extra)
        if extra:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        handler = {"codegen": _cmd_codegen, "check-paper": _cmd_check_paper,
                   "simulate": _cmd_simulate, "tune-omega": _cmd_tune_omega, "demo": _cmd_demo,
                   "sweep": _cmd_sweep, "sweeps": _cmd_sweeps,
                   "embedded": _cmd_embedded}[command]
        return handler(args)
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
