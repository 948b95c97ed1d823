"""``maglev-sym embedded CHECK``: the embedded-grade checks of the generated C (exit 0
pass, 1 fail, 2 bad usage or a missing tool, the message naming the Debian package).

Each check's implementation is imported when it runs (``--help`` stays fast).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..files.atomic_io import OutputPathError
from .common import EXIT_BAD_ARGS, Parser, add_command, fail, output_folder, positive_float

__all__ = ["NAME", "HELP", "add_parser", "run", "cmd_report", "cmd_pil", "cmd_pil_step",
           "cmd_static", "cmd_sanitize", "cmd_fuzz", "cmd_cross"]


NAME = "embedded"
HELP = "embedded-grade checks of the generated C (exit 0 pass, 1 fail, 2 bad usage or a missing tool)"

#: check -> the name of its handler here (looked up when it runs, so a test can replace one)
_HANDLERS = {"report": "cmd_report", "pil": "cmd_pil", "pil-step": "cmd_pil_step",
             "static-analysis": "cmd_static",
             "sanitize": "cmd_sanitize", "fuzz": "cmd_fuzz", "cross": "cmd_cross"}


def add_parser(sub):
    """Add ``embedded`` and its checks to the subcommands ``sub``."""
    e = add_command(sub, NAME, HELP)
    e.add_argument("--build-dir", holds="output folder", default=None,
                   help="folder for build artifacts and the compile cache (default: "
                        "build/embedded of the checkout)")
    esub = e.add_subparsers(dest="embedded_command", required=True, parser_class=Parser,
                            metavar="CHECK")
    r = add_command(esub, "report", "run every check and write docs/EMBEDDED.md")
    r.add_argument("--out", holds="output file", default=None, help="output file (default: docs/EMBEDDED.md)")
    r.add_argument("--fuzz-seconds", type=positive_float, default=20.0, help="fuzzing time, s")
    r = add_command(esub, "pil", "processor-in-the-loop on QEMU (mps2-an386 / an385)")
    r.add_argument("--target", default="all", choices=["all", "cortex-m4f", "cortex-m3"],
                   help="board")
    r = add_command(esub, "pil-step", "closed-loop PIL of the firmware step API on QEMU's "
                    "Cortex-M4F (bit-exact replay, instructions per step); writes its section "
                    "of docs/EMBEDDED.md")
    r.add_argument("--out", holds="output file", default=None,
                   help="the document whose section it writes (default: docs/EMBEDDED.md)")
    r = add_command(esub, "static-analysis", "cppcheck + MISRA, gcc -fanalyzer, clang-tidy")
    r.add_argument("--matrix", holds="output file", default=None, metavar="FILE",
                   help="also write the MISRA C:2012 compliance matrix (Markdown; the "
                        "checkout's is docs/MISRA.md; default: none)")
    r.add_argument("--update-deviations", action="store_true",
                   help="rewrite the deviation table: drop stale entries, add a TODO entry per "
                        "new construct (the reasons stay for a human to write)")
    add_command(esub, "sanitize", "ASan + UBSan test driver")
    r = add_command(esub, "fuzz", "libFuzzer over the generated functions")
    r.add_argument("--seconds", type=positive_float, default=30.0,
                   help="fuzzing time, s")
    add_command(esub, "cross", "cross-compile and print sizes")
    e.set_defaults(run=run)
    return e


def run(args) -> int:
    """Run the chosen check; a missing tool is exit 2 with the Debian package named."""
    from ..embedded.toolchain import ToolMissingError

    if args.build_dir is not None:  # before any check runs (minutes): a file or a typo is refused now
        try:
            output_folder(args.build_dir, "--build-dir")
        except OutputPathError as exc:
            return fail(NAME, exc)
    try:
        return globals()[_HANDLERS[args.embedded_command]](args)
    except ToolMissingError as exc:
        fail("embedded", exc)
        return EXIT_BAD_ARGS


def _build(args) -> Path:
    """The build folder; the compile cache defaults to its ``cache`` folder (content-addressed:
    a rerun rebuilds and reanalyses only what changed)."""
    from ..embedded.compile_cache import ENV
    from ..embedded.toolchain import REPO

    base = Path(args.build_dir) if args.build_dir is not None else REPO / "build" / "embedded"
    os.environ.setdefault(ENV, str(base / "cache"))
    return base


def cmd_report(args) -> int:
    from ..embedded.report import write_report
    from ..files.atomic_io import OutputPathError, check_output_path

    if args.out is not None:  # before the checks run (minutes); its folder must exist
        try:
            check_output_path(args.out, what="--out")
        except OutputPathError as exc:
            return fail(NAME, exc)
    path, verdict = write_report(Path(args.out) if args.out is not None else None, _build(args),
                                 args.fuzz_seconds)
    print(f"wrote {path}")
    for k, v in verdict.items():
        print(f"  {'PASS' if v else 'FAIL'}  {k}")
    return 0 if all(verdict.values()) else 1


def cmd_pil(args) -> int:
    from ..embedded.pil import PIL_BOARDS, run_pil
    from ..embedded.pil_data import record

    targets = list(PIL_BOARDS) if args.target == "all" else [args.target]
    data = record()
    ok = True
    for t in targets:
        res = run_pil(t, _build(args), data)
        nt = res.nested_trajectory
        print(f"PIL {t} on {res.machine}: {'PASS' if res.passed else 'FAIL'} "
              f"(QEMU {res.seconds:.1f} s, exit {res.exit_code})")
        if nt is not None:
            print(f"  nested, {nt.n} recorded points: float {nt.f_bit_exact} bit-identical to "
                  f"the host (max {nt.f_max_ulp} ulp), double {nt.d_bit_exact} (max "
                  f"{nt.d_max_ulp} ulp); u differs where libm agrees: "
                  f"float {res.libm['f']['u_differs_where_libm_agrees']}, "
                  f"double {res.libm['d']['u_differs_where_libm_agrees']}; "
                  f"float vs double ratio {nt.max_ratio_vs_double:.3f} (bound 1)")
            print(f"  closed loop double: max deviation {res.loop_double['max_rel_state']:.2e}; "
                  f"float controller vs host twin: {res.loop_float['max_rel_state']:.2e}")
            print("  peak stack incl. libm (typ/worst, bytes): nested float "
                  f"{res.stack[('nested', 'f')]}, double {res.stack[('nested', 'd')]}")
        for v, e in res.error_paths.items():
            print(f"  error paths ({'float' if v == 'f' else 'double'}): {e['calls']} calls "
                  f"(statuses {e['statuses']}), {e['wrong_status']} wrong status, "
                  f"{e['written']} wrote an output on error")
        for f in res.failures:
            print(f"  FAIL: {f}")
        ok &= res.passed
    return 0 if ok else 1


def cmd_pil_step(args) -> int:
    from ..embedded.pil_step import run_step_pil
    from ..embedded.pil_step_report import section_lines, write_section
    from ..files.atomic_io import check_output_path

    if args.out is not None:  # before the run (a minute); its folder must exist
        try:
            check_output_path(args.out, what="--out")
        except OutputPathError as exc:
            return fail(NAME, exc)
    res = run_step_pil("cortex-m4f", _build(args))
    path = write_section(res, Path(args.out) if args.out is not None else None)
    for ln in section_lines(res):
        if ln.startswith(("* **", "### Result")):
            print(ln.replace("**", "").lstrip("#* "))
    for f in res.failures:
        print(f"  FAIL: {f}")
    print(f"wrote {path}")
    return 0 if res.passed else 1


def _print_static(res) -> None:
    for k, v in res.versions.items():
        print(f"{k}: {v}")
    changes = res.table.generator_changes
    for key, fs in sorted(res.by_rule().items()):
        n_out = sum(not f.accepted for f in fs)
        if n_out == 0:
            tag = "accepted"
        elif key in changes:
            tag = f"FIX (generator change {changes[key]})"
        else:
            tag = f"UNEXPLAINED {n_out}"
        bad = next((f for f in fs if not f.accepted), fs[0])
        print(f"  {tag:32s} {key[0]:20s} {key[1]:40s} x{len(fs)}  e.g. {bad.file}:{bad.line} "
              f"{bad.function} {bad.message[:60]}")
    for t, why in res.skipped.items():
        print(f"  SKIPPED {t}: {why}")
    for d in res.stale:
        print(f"  STALE (accepts nothing) {d.tool} {d.rule}: {d.construct}")
    for d in res.placeholders:
        print(f"  NOT ARGUED {d.tool} {d.rule} at {d.site}")


def cmd_static(args) -> int:
    from ..embedded.misra_matrix import render
    from ..embedded.static_analysis import explain, run_static_analysis
    from ..embedded.static_deviations import TABLE, updated_table, write_table
    from ..files.atomic_io import atomic_write_text, check_output_path

    matrix = getattr(args, "matrix", None)
    if matrix is not None:  # before the analysis (minutes on a cold cache)
        try:
            check_output_path(matrix, what="--matrix", suffixes=(".md",))
        except OutputPathError as exc:
            return fail(NAME, exc)
    res = run_static_analysis(base=_build(args))
    if getattr(args, "update_deviations", False):
        table, dropped, added = updated_table(res.findings, res.table)
        write_table(table)
        print(f"wrote {TABLE}: {len(dropped)} stale entries dropped, {len(added)} new constructs "
              "added with a TODO reason (write the argument, or fix the generator)")
        res = explain(res, table)
    _print_static(res)
    if matrix is not None:
        atomic_write_text(matrix, render(res))
        print(f"wrote {matrix}")
    print(f"static analysis: {len(res.findings)} findings, {len(res.unexplained)} not accepted "
          f"by an argued deviation, {len(res.stale)} stale deviations -> "
          f"{'PASS' if res.passed else 'FAIL'}")
    return 0 if res.passed else 1


def cmd_sanitize(args) -> int:
    from ..embedded.sanitize import run_sanitize

    res = run_sanitize(_build(args))
    sys.stdout.write("".join(ln + "\n" for ln in res.stdout.splitlines()
                             if not ln.startswith("covered ")))
    for prec, names in res.covered.items():
        print(f"  {prec}: {len(names)} functions covered ({', '.join(names)})")
    if res.stderr:
        sys.stderr.write(res.stderr[-20000:])
    print(f"sanitize ({res.compiler}, -fsanitize=address,undefined): {res.calls} calls, "
          f"{res.contract_failures} contract failures, exit {res.returncode} -> "
          f"{'PASS' if res.passed else 'FAIL'}")
    for fname, d in res.divzero_sites.items():
        print(f"  informational, float-divide-by-zero sites in {fname}: "
              + ", ".join(f"{k} x{len(v)}" for k, v in sorted(d.items())))
    return 0 if res.passed else 1


def cmd_fuzz(args) -> int:
    from ..embedded.fuzz import run_fuzz

    res = run_fuzz(args.seconds, _build(args))
    print(res.log_tail)
    print(f"fuzz: {res.runs} executions in {res.seconds:g} s, corpus {res.corpus_size}, "
          f"statuses reached {res.status_counts} -> {'PASS' if res.passed else 'FAIL'}")
    return 0 if res.passed else 1


def cmd_cross(args) -> int:
    from ..embedded.cross import cross_report

    for o in cross_report(_build(args) / "cross"):
        print(f"{o.target:11s} {o.variant:6s} {o.opt}: text {o.text} data {o.data} bss {o.bss}; "
              f"double helpers/libm: {o.double_calls or 'none'}")
    return 0
