"""``python -m maglev_sym.embedded {report,pil,static-analysis,sanitize,fuzz,cross}``.

Exit status 0 when the check passes, 1 when it fails, 2 on bad usage or a
missing tool (the message names the Debian package).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .toolchain import REPO, ToolMissingError


def _build(args) -> Path:
    return Path(args.build_dir) if args.build_dir else REPO / "build" / "embedded"


def cmd_report(args) -> int:
    from .report import write_report

    path, verdict = write_report(Path(args.out) if args.out else None, _build(args),
                                 args.fuzz_seconds)
    print(f"wrote {path}")
    for k, v in verdict.items():
        print(f"  {'PASS' if v else 'FAIL'}  {k}")
    return 0 if all(verdict.values()) else 1


def cmd_pil(args) -> int:
    from .pil import PIL_BOARDS, record, run_pil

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


def cmd_static(args) -> int:
    from .static_analysis import ALLOWED, GENERATOR_CHANGES, run_static_analysis

    res = run_static_analysis(base=_build(args))
    for k, v in res.versions.items():
        print(f"{k}: {v}")
    for key, fs in sorted(res.by_rule().items()):
        if all(f.allowed for f in fs):
            tag = "allowed"
        elif key in ALLOWED:
            tag = f"UNEXPLAINED {sum(not f.allowed for f in fs)} (outside allowance/pins)"
        elif key in GENERATOR_CHANGES:
            tag = f"FIX (generator change {GENERATOR_CHANGES[key]})"
        else:
            tag = "UNEXPLAINED"
        print(f"  {tag:32s} {key[0]:20s} {key[1]:40s} x{len(fs)}  e.g. {fs[0].file}:{fs[0].line} "
              f"{fs[0].message[:70]}")
    for t, why in res.skipped.items():
        print(f"  SKIPPED {t}: {why}")
    for e in res.pin_errors:
        print(f"  PIN {e}")
    n = len(res.unexplained)
    print(f"static analysis: {len(res.findings)} findings, {n} not in the allow-list -> "
          f"{'PASS' if res.passed else 'FAIL'}")
    return 0 if res.passed else 1


def cmd_sanitize(args) -> int:
    from .sanitize import run_sanitize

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
    from .fuzz import run_fuzz

    res = run_fuzz(args.seconds, _build(args))
    print(res.log_tail)
    print(f"fuzz: {res.runs} executions in {res.seconds:g} s, corpus {res.corpus_size}, "
          f"statuses reached {res.status_counts} -> {'PASS' if res.passed else 'FAIL'}")
    return 0 if res.passed else 1


def cmd_cross(args) -> int:
    from .cross import cross_report

    for o in cross_report(_build(args) / "cross"):
        print(f"{o.target:11s} {o.variant:6s} {o.opt}: text {o.text} data {o.data} bss {o.bss}; "
              f"double helpers/libm: {o.double_calls or 'none'}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maglev_sym.embedded",
                                 description="Embedded-grade checks of the generated C.")
    ap.add_argument("--build-dir", help="folder for build artifacts (default build/embedded)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("report", help="run every check and write docs/EMBEDDED.md")
    p.add_argument("--out", help="output file (default docs/EMBEDDED.md)")
    p.add_argument("--fuzz-seconds", type=float, default=20.0)
    p = sub.add_parser("pil", help="processor-in-the-loop on QEMU (mps2-an386 / an385)")
    p.add_argument("--target", default="all", choices=["all", "cortex-m4f", "cortex-m3"])
    sub.add_parser("static-analysis", help="cppcheck + MISRA, gcc -fanalyzer, clang-tidy")
    sub.add_parser("sanitize", help="ASan + UBSan test driver")
    p = sub.add_parser("fuzz", help="libFuzzer over every public function (both variants, "
                       "single and batch)")
    p.add_argument("--seconds", type=float, default=30.0)
    sub.add_parser("cross", help="cross-compile and print sizes")
    args = ap.parse_args(argv)
    cmds = {"report": cmd_report, "pil": cmd_pil, "static-analysis": cmd_static,
            "sanitize": cmd_sanitize, "fuzz": cmd_fuzz, "cross": cmd_cross}
    try:
        return cmds[args.cmd](args)
    except ToolMissingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
