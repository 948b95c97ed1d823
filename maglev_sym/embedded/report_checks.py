"""Sections 5-8 of docs/EMBEDDED.md: static analysis, sanitizers, fuzzing and the
generator changes requested, from :func:`.report_collect.collect`.

Each ``section_*`` appends Markdown lines to ``L`` (and its checks to ``verdict``).
"""

from __future__ import annotations

from . import api, cases
from .fuzz import counted_names
from .markdown import table
from .sanitize import SANITIZE_FLAGS
from .static_analysis import CLANG_TIDY_CHECKS, analysed_sources
from .static_deviations import load_table
from .toolchain import generated_dir

__all__ = ["GENERATOR_CHANGE_TEXT", "section_static", "section_sanitize", "section_fuzz",
           "section_changes"]

#: the changes to maglev_sym/codegen this work needs (docs/EMBEDDED.md, final section)
GENERATOR_CHANGE_TEXT = {
    "G1": ("`c_printer.print_kernel` (and the batch wrapper in `render.render_wrapper`): one "
           "declaration per line (`double w0;` `double w1;` ..., `long nbad = 0;` separately) "
           "instead of `double w0, w1, ...;`",
           "cppcheck misra-c2012-12.3, clang-tidy readability-isolate-declaration"),
    "G2": ("`render._validators`, `render.render_wrapper`, `render.render_source`: name the "
           "static helpers and kernels with the variant's prefix (`maglevf_all_finite`, "
           "`maglevf_k_nested`, ... in maglev_f32.c; `k.check` mapped to the prefix), so that "
           "no internal-linkage identifier is shared by the two translation units",
           "cppcheck misra-c2012-5.9"),
    "G3": ("`render._validators` / `render.render_wrapper`: explicit parentheses and pointer "
           "comparisons in the validators, "
           "`(x == NULL) || ...`, batch rows as `(x != NULL) ? &x[i * MAGLEV_NX] : NULL` "
           "(with `#include <stddef.h>`)",
           "cppcheck misra-c2012-12.1"),
    "G4": ("`render.render_wrapper` (batch): no multiplication by a stride of 1 (`&t[i]`, "
           "`&u[i]`, `&out[i]` when the length is 1)",
           "cppcheck misra-c2012-2.2"),
    "G5": ("`render._validators` / `render.render_wrapper`: single point of exit: the checks "
           "as one `if / else if` chain assigning `status`, one `return status;` at the end; "
           "`all_finite` / `all_positive` accumulate a flag instead of returning early; the "
           "loop counters declared in the innermost block that uses them",
           "cppcheck misra-c2012-15.5 (and cppcheck variableScope, which appears once the "
           "early returns are gone)"),
    "G6": ("`cmake.render_cmake`: `set_target_properties(${lib} PROPERTIES C_STANDARD 99 "
           "C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)` and, for GNU/Clang, "
           "`target_compile_options(${lib} PRIVATE -ffp-contract=off -ffunction-sections "
           "-fdata-sections)`",
           "CMake compiles `C_STANDARD 99` as `-std=gnu99`, under which GCC fuses a*b+c into "
           "fused multiply-adds on FPU targets (see the contraction row of section 1): the "
           "results then differ from the host build, from the PIL-verified firmware and from "
           "the rounding model of section 2"),
    "G7": ("`c_printer.print_guarded_kernel` (used by `render.render_source` for every "
           "function with domain checks): single-assignment work variables, each check "
           "evaluated on its own aux value before any instruction that depends on it, the "
           "kernel returning the status; cppcheck variableScope: each w declared in the "
           "block that assigns it",
           "sqrt of a negative radicand (errno EDOM, FE_INVALID, a library sqrtf call on the "
           "M4F) and divisions by sin^2 x1 or by p (FE_DIVBYZERO) on the inputs the checks "
           "reject (docs/C_CONTRACT.md)"),
    "G8": ("`Vector.c_validator`, `c_range_helpers`: positive fields are normal numbers "
           "(>= DBL_MIN / FLT_MIN), the plant's derived constants (numerator, denominator, "
           "quotient) finite and normal; `stage_*` umax: NaN / <= 0 invalid, +inf "
           "(`MAGLEV_NO_LIMIT`) no limit; `#error` under -ffast-math / -ffinite-math-only",
           "subnormal or overflowing parameters failing later as status 6, limits that failed "
           "open, isfinite() folded away (docs/C_CONTRACT.md)"),
}


def _static_status(fs, changes) -> str:
    """The table's status cell of one (tool, rule): the constructs that accept its findings."""
    n_out = sum(not f.accepted for f in fs)
    key = fs[0].key
    if n_out and key in changes:
        return f"**to fix: generator change {changes[key]}**"
    if n_out:
        return f"**{n_out} not accepted by an argued deviation**"
    parts = []
    for d in dict.fromkeys(f.deviation for f in fs):
        n = sum(f.deviation is d for f in fs)
        parts.append(f"{n} in {d.construct} (`{d.site}`" + (f", lines `{d.line}`" if d.line else "")
                     + (f", messages `{d.message}`" if d.message else "") + f"): {d.reason}")
    return "accepted: " + "; ".join(parts)


def section_static(r, L, verdict):
    L.append("## 5. Static analysis\n")
    res = r["static"]
    if res is None:
        verdict["static analysis"] = False
        return
    verdict["static analysis: no unexplained finding"] = res.passed
    changes, misra = res.table.generator_changes, res.table.misra_rules
    L.append("`python -m maglev_sym.embedded static-analysis` (`make static-analysis`) runs, on "
             + " and ".join(f"`generated/{p.name}`" for p in analysed_sources()) + ": "
             + "; ".join(f"{k} ({v})" for k, v in res.versions.items())
             + f". cppcheck: `--enable=all --inconclusive --std=c99 --addon=misra` (rule numbers "
             f"only: the MISRA rule texts are not distributed with cppcheck). clang-tidy checks: "
             f"`{CLANG_TIDY_CHECKS}` (includes the clang static analyzer). Findings are accepted "
             "by rule and generator construct, each argued once, in the deviation table "
             "`maglev_sym/embedded/static_deviations.json` (`--update-deviations` drops stale "
             "entries and adds a TODO entry per new construct; a new controller needs none). "
             "It exits 1 on a finding no argued entry accepts and on an entry that accepts "
             "nothing.\n")
    rows = []
    for key, fs in sorted(res.by_rule().items()):
        tool_, rule = key
        st = _static_status(fs, changes)
        st = st.replace("{stem}", api.plant().file_stem).replace("|", "\\|")
        r_ = rule.replace("misra-c2012-", "MISRA ")
        if rule.startswith("misra-c2012-"):
            r_ += f" ({misra.get(rule[12:], '')})"
        rows.append([tool_, r_, len(fs), ", ".join(sorted({f.file for f in fs})), st])
    if rows:
        L.append(table(["tool", "rule", "findings", "files", "status"], rows))
    tools_clean = sorted(set(res.versions) - {f.tool for f in res.findings})
    L.append(f"No finding at all from: {', '.join(tools_clean) or 'none'}. "
             f"Findings not accepted: {len(res.unexplained)}; deviations that accept nothing: "
             f"{len(res.stale)}; deviations not argued: {len(res.placeholders)}"
             + (" (each maps to a requested generator change, section 8; until they are made "
                "`make static-analysis` fails)."
                if res.unexplained and all(f.key in changes for f in res.unexplained)
                else ".") + "\n")


def section_sanitize(r, L, verdict):
    L.append("## 6. Sanitizers\n")
    n_inv = len(cases.invalid_vectors())
    pname = "PlantParams.VECTOR"
    st = cases.stage_roles()
    lg = (api.plant().params.names[st[0].low_gain_elem] + "_c"
          if st and st[0].low_gain_elem >= 0 else "(none)")
    res = r["sanitize"]
    if res is None:
        verdict["sanitizers"] = False
        return
    verdict["sanitizers: zero reports"] = res.passed
    L.append(f"`maglev_sym/embedded/sanitize_driver.c` (C, not ctypes) built with {res.compiler} "
             f"`{' '.join(SANITIZE_FLAGS)}` calls every function of both variants (the "
             "header's `MAGLEV_FOR_EACH_FUNCTION`), from the nominal point "
             "`MAGLEV_DEFAULT_<kind>`: valid "
             "inputs; NULL in each argument and in `out`; NaN, +inf, -inf in every element; "
             "for every validated argument (for the fused stages `plant` and `plant_ctrl`) "
             f"{n_inv} vectors each violating a declared constraint (`harness_cases.h`, "
             "written by `maglev_sym.embedded.cases` from the `Vector` declarations: 0, -0 "
             "and -1 in each positive field, random points violating `alpha*K >= 2*beta` or "
             "`t_f > t_i` in both precisions); "
             "for every wrapper check of the `FunctionSpec`: the gap's zeros in [-pi, pi] and "
             "a point below `MAGLEV_SIN_MIN`, zero and 1e-30 current, no real current; "
             "extreme finite "
             "values (+-max, +-1e-300, subnormals, +-0, 1e15, 7e4) in every element; 4000 "
             "pseudo-random inputs of magnitudes 1e-40..1e40 per function; the batch entry "
             "points (mixed rows, n = 0, status = NULL, out = NULL). Every argument is an "
             "exact-size heap copy, so any read or write past a documented length is an "
             "AddressSanitizer report. Checked on every call: status in range, the expected "
             "status, outputs untouched on error, finite outputs on success, and for the "
             "fused stages `|u| <= umax` when `umax > 0`. The stages are also checked against "
             "their parts (the controller and the plant vector field, found in the manifest "
             "by their argument kinds and outputs), with a controller model that differs from "
             f"the plant (`{pname}.sample`, spread {cases.MODEL_SPREAD}) and `umax` in "
             "{0, -0, -1, -1e30, 1e30, 1e-3, 1, 5, 30, 1e4}: u equals "
             "the controller evaluated on `plant_ctrl` (within 1e-12 relative in double, 1e-4 "
             "in float) or exactly `+-umax` where that exceeds the limit; xdot equals "
             f"`plant_rhs(x, u, plant)` to the same tolerance; `{lg} = 1e-30` in `plant_ctrl` "
             "is `MAGLEV_ERR_LOW_GAIN` (p comes from the controller's model) while the same "
             "value in `plant` is not.\n")
    L.append(f"Result: {res.calls} calls, {res.contract_failures} contract failures, sanitizer "
             f"reports: {'none' if res.passed else 'YES (see the sanitize command output)'}.\n")
    if res.divzero_sites:
        rows = []
        for fname, d in res.divzero_sites.items():
            for fn, lines in sorted(d.items()):
                rows.append([fname, f"`{fn}`", len(lines)])
        L.append("Informational, not a failure: `-fsanitize=float-divide-by-zero` (not part of "
                 "`undefined`, because IEEE 754 / C99 Annex F define x/0) reports a division by "
                 "zero at these sites, reached with finite inputs whose products underflow to 0 "
                 "(e.g. parameters ~1e-40 among the driver's random magnitudes 1e-40..1e40). "
                 "The domain checks (air gap, gain, radicand) run before the operations they "
                 "guard (G7), so a singular angle or a zero current never reaches a division "
                 "(tests/test_c_contract.py checks the FP flags); an underflowed intermediate "
                 "is not known before it is computed. The contract holds at every such call "
                 "(checked by the driver: outputs untouched on a nonzero status, finite on "
                 "status 0). On the Cortex-M4F this only sets the FPU's sticky DZC flag "
                 "(divide-by-zero traps are not available on that FPU).\n")
        L.append(table(["file", "kernel", "sites"], rows))


def section_fuzz(r, L, verdict):
    FUNCTION_NAMES = counted_names()
    L.append("## 7. Fuzzing\n")
    res = r["fuzz"]
    if res is None:
        verdict["fuzzing"] = False
        return
    verdict["fuzzing: no crash"] = res.passed
    verdict["fuzzing: every function's success path reached"] = all(
        res.status_counts.get(f, [0])[0] > 0 for f in FUNCTION_NAMES)
    L.append(f"`fuzz_harness.c` with {res.compiler} `-fsanitize=fuzzer,address,undefined` "
             "covers the whole public C API: every function of `generated/manifest.json` "
             "(the header's `MAGLEV_FOR_EACH_FUNCTION`) in "
             "both variants (`maglev_*` double, `maglevf_*` float) and their `_batch` forms "
             "(1..4 rows). Byte 0 selects the function, byte 1 the variant, batch, row count "
             "and optionally a NULL pointer argument; the rest is decoded slot by slot into "
             "the nominal (valid) value `MAGLEV_DEFAULT_<kind>`, a scaled nominal value, a "
             "special value (NaN, +-Inf, +-0, subnormals, huge, +-pi, the thresholds, float "
             "limits) or a raw double (saturated to float for the float variant), so that "
             "both the error and the success paths are reached. Checked on every call: "
             "status in 0..7, outputs untouched (sentinel) on a nonzero status, every output "
             "finite on status 0, nothing written past the outputs, `|u| <= umax` (stages, "
             "`umax > 0`), and for the batch forms a return value equal to the number of "
             "failed rows and rows identical to the single-point call. Seed corpus: the "
             "nominal point of every function (stages: `plant_ctrl = plant`, `umax = "
             f"{api.header_defaults()['umax'][0]:g}` V), one NaN variant of each, and a "
             "NULL-pointer case. The replay counts one entry per manifest function, variant "
             "and form, named by the harness itself (checked against the manifest).\n")
    L.append(f"Result: {res.runs} executions in {res.seconds:g} s, "
             f"{'no crash, no sanitizer report' if res.passed else 'FAILED'}; final corpus "
             f"{res.corpus_size} inputs, which reach these statuses (count per status code "
             "0..7; the batch forms count one per row):\n")
    L.append(table(["function"] + [str(i) for i in range(8)],
                   [[f"`{f}`"] + res.status_counts.get(f, [0] * 8) for f in FUNCTION_NAMES]))


def section_changes(r, L):
    changes = load_table().generator_changes
    L.append("## 8. Generator changes requested\n")
    L.append("Nothing in `generated/` is edited by hand; these changes belong in "
             "`maglev_sym/codegen` (then `make codegen`). Pending = still visible in this run.\n")
    pending = set()
    res = r["static"]
    if res is not None:
        pending = {changes[f.key] for f in res.findings if f.key in changes}
    cm = (generated_dir() / "CMakeLists.txt").read_text()
    if "C_EXTENSIONS OFF" not in cm and "ffp-contract=off" not in cm:
        pending.add("G6")
    rows = [[g, "pending" if g in pending else "done", what, why]
            for g, (what, why) in GENERATOR_CHANGE_TEXT.items()]
    L.append(table(["change", "status", "what to emit", "removes / why"], rows))
