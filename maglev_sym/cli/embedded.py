"""``maglev-sym embedded CHECK``: the embedded-grade checks of the generated C (exit 0
pass, 1 fail, 2 bad usage or a missing tool)."""

from __future__ import annotations

from ..embedded import __main__ as checks
from ..embedded.toolchain import ToolMissingError
from .common import EXIT_BAD_ARGS, Parser, add_command, fail

__all__ = ["add_parser", "run"]

#: check -> the name of its function in :mod:`maglev_sym.embedded.__main__`
_HANDLERS = {"report": "cmd_report", "pil": "cmd_pil", "static-analysis": "cmd_static",
             "sanitize": "cmd_sanitize", "fuzz": "cmd_fuzz", "cross": "cmd_cross"}


def add_parser(sub):
    """Add ``embedded`` and its checks to the subcommands ``sub``."""
    e = add_command(sub, "embedded", "embedded-grade checks of the generated C (exit 0 pass, 1 fail, "
             "2 bad usage or a missing tool)")
    e.add_argument("--build-dir", default=None,
                   help="folder for build artifacts (default: build/embedded of the checkout)")
    esub = e.add_subparsers(dest="embedded_command", required=True, parser_class=Parser,
                            metavar="CHECK")
    r = add_command(esub, "report", "run every check and write docs/EMBEDDED.md")
    r.add_argument("--out", default=None, help="output file (default: docs/EMBEDDED.md)")
    r.add_argument("--fuzz-seconds", type=float, default=20.0, help="fuzzing time, s")
    r = add_command(esub, "pil", "processor-in-the-loop on QEMU (mps2-an386 / an385)")
    r.add_argument("--target", default="all", choices=["all", "cortex-m4f", "cortex-m3"],
                   help="board")
    add_command(esub, "static-analysis", "cppcheck + MISRA, gcc -fanalyzer, clang-tidy")
    add_command(esub, "sanitize", "ASan + UBSan test driver")
    r = add_command(esub, "fuzz", "libFuzzer over the generated functions")
    r.add_argument("--seconds", type=float, default=30.0, help="fuzzing time, s")
    add_command(esub, "cross", "cross-compile and print sizes")
    e.set_defaults(run=run)
    return e


def run(args) -> int:
    """Run the chosen check; a missing tool is exit 2 with the Debian package named."""
    try:
        return getattr(checks, _HANDLERS[args.embedded_command])(args)
    except ToolMissingError as exc:
        fail("embedded", exc)
        return EXIT_BAD_ARGS
