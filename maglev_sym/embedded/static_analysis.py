"""Static analysis of the generated C: cppcheck (+ MISRA C:2012 addon), gcc -fanalyzer,
clang-tidy (including the clang static analyzer) and clang -Weverything.

The analysed files are the default plant's API, ``<stem>.c`` and ``<stem>_f32.c``
(``maglev.c``, ``maglev_f32.c``, with their headers); the simulator and other plants'
files are not part of the analysis.  Every finding is either covered by an
:class:`Allowance` of :data:`ALLOWED` -- per (tool, rule), restricted to sites (file and
enclosing function, not line numbers) and optionally to the source line's text, with the
reason that is true at those sites -- *and* at a site whose number of findings is pinned
in :data:`.static_pins.PINNED`, or it fails the run (``python -m maglev_sym.embedded
static-analysis`` exits 1).  Findings
that *should* be fixed are never allowed: :data:`GENERATOR_CHANGES` names the
change to ``maglev_sym.codegen`` that removes each of them.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from ..spec.vectors import REL_TOL_VALUE as _TOL
from . import api
from .toolchain import FLOAT_STRICT, build_dir, run, tool

__all__ = ["ALLOWED", "Allowance", "site_of", "GENERATOR_CHANGES", "CLANG_TIDY_CHECKS", "Finding",
           "AnalysisResult", "run_static_analysis", "MISRA_RULES", "analysed_sources"]


def analysed_sources(source_dir: Path | None = None) -> list[Path]:
    """The default plant's double and float API sources (selected by its file stem)."""
    src = api.sources(source_dir)
    return [src["double"], src["float"]]

CLANG_TIDY_CHECKS = ",".join([
    "-*", "clang-analyzer-*", "bugprone-*", "cert-*", "misc-*", "performance-*",
    "portability-*", "readability-*", "concurrency-*"])

@dataclass(frozen=True)
class Allowance:
    """Why some findings of one (tool, rule) are not defects, and where.

    ``sites``: a regular expression the finding's site (``file:function``, see
    :func:`site_of`) must match in full, ``{stem}`` standing for the default plant's file
    stem and ``{p}`` for its function prefixes (``maglev_`` or ``maglevf_``); ``line``: a
    regular expression the source line must match (None: any), ``{P}`` standing for the
    macro prefixes (``MAGLEV_`` or ``MAGLEVF_``).  A finding is explained only if an
    allowance covers it *and* the number of findings of its rule at its site equals the
    count pinned in :data:`.static_pins.PINNED`: one more violation at an allowed site, or
    one at a new site, fails the run.
    """

    reason: str
    sites: str
    line: str | None = None

    def covers(self, f) -> bool:
        pl = api.plant()
        pat = self.sites.format(stem=re.escape(pl.file_stem),
                                p=f"(?:{pl.prefix}|{pl.float_prefix})")
        if re.fullmatch(pat, f.site) is None:
            return False
        pattern = None if self.line is None else self.line.format(
            P=f"(?:{pl.macro_prefix}|{pl.float_prefix.upper()})")
        return pattern is None or re.search(pattern, f.text) is not None


_HEADERS = r"{stem}(?:_f32)?\.h"
_SOURCES = r"{stem}(?:_f32)?\.c"

#: (tool, rule) -> the allowances of that rule: findings that are explained, not defects
ALLOWED = {
    ("cppcheck", "misra-c2012-8.7"): (Allowance(
        "advisory rule 8.7 (no external linkage for an object or function referenced in only "
        "one translation unit): the maglev_* / maglevf_* functions are the public API of a "
        "library; their callers are the application's translation units, which are not part "
        "of the analysed set", sites=_SOURCES + r":{p}\w+"),),
    ("cppcheck", "unusedFunction"): (Allowance(
        "same reason as 8.7: public API functions of a library are called by the application, "
        "not by the library", sites=_SOURCES + r":{p}\w+"),),
    ("cppcheck", "misra-c2012-2.5"): (Allowance(
        "advisory rule 2.5 (unused macro): only the header's interface macros for the "
        "application and the test harnesses -- the function X-macro and its counts "
        "(FOR_EACH_FUNCTION, NFUNCTIONS, MAX_ARGS, MAX_OUT), the argument lengths LEN_<kind> "
        "and nominal values DEFAULT_<kind>, the version and derivation hash VERSION_* and "
        "DERIVATION_HASH (for the application's #if checks), the stages' NO_LIMIT, the "
        "tick-count entry points' X-macro count NTICK_FUNCTIONS, and the "
        "simulator's status codes SIM_* (used by maglev_sim.c, which is not in the analysed "
        "set); the library's own translation units have no use for them",
        sites=_HEADERS + r":#define \w+",
        line=r"^#define {P}(FOR_EACH_FUNCTION|NFUNCTIONS|MAX_ARGS|MAX_OUT|LEN_\w+|"
             r"DEFAULT_\w+|VERSION_(MAJOR|MINOR|PATCH|STRING)|DERIVATION_HASH|SIM_\w+|NO_LIMIT|"
             r"NTICK_FUNCTIONS)\b"),),
    ("cppcheck", "misra-c2012-21.15"): (Allowance(
        "required rule 21.15 (memcpy's pointer arguments of compatible types) in the range "
        "helper all_finite only: it copies a double (float) into a uint64_t (uint32_t) to "
        "test the exponent field with integer operations, the one well-defined way in C to "
        "read an object's representation without a floating-point compare (isfinite() was "
        "vectorised by GCC into packed ordered compares, which raise FE_INVALID on a quiet "
        "NaN; docs/C_CONTRACT.md); the sizes are equal and every bit pattern is a valid "
        "unsigned integer", sites=_SOURCES + r":{p}all_finite",
        line=r"memcpy\(&bits, &v\[i\], sizeof\(bits\)\)"),),
    ("cppcheck", "misra-c2012-20.7"): (Allowance(
        "required rule 20.7 (parenthesised macro parameters) on the X-macro "
        "FOR_EACH_FUNCTION(X) and FOR_EACH_TICK_FUNCTION(X): its parameter X is the name of "
        "a function-like macro applied to token lists (function names and argument kinds), "
        "not an expression; `(X)(...)` would not invoke the macro at all. Only those lines are covered",
        sites=_HEADERS + r":#define \w+FOR_EACH_(?:TICK_)?FUNCTION",
        line=r"^#define {P}FOR_EACH_(?:TICK_)?FUNCTION\(X\)"),),
    ("clang-tidy", "readability-identifier-length"): (
        Allowance(
            "kernels with domain checks: the work variables w0..wN, one per CasADi "
            "instruction and assigned once (CasADi live_variables off, so that each check is "
            "placed before the operations it guards), and the documented argument names "
            "(x, u, t, F); a w is a node of the printed expression graph, a longer name "
            "would not make it more readable", sites=_SOURCES + r":{p}k_(?!ref_)\w+"),
        Allowance(
            "reference kernels (no domain check): CasADi's work vector with live-variable "
            "allocation, so w0..wN are reused slots (registers), not quantities, and the "
            "argument t of the documented API", sites=_SOURCES + r":{p}k_ref_\w+"),
        Allowance(
            "the double-float arithmetic of the *_ticks entry points: the names of the "
            "published error-free transformations (Knuth's two-sum s + e = a + b, Dekker's "
            "two-product p + e = a * b with the split halves ah, al, bh, bl and x = fl(a b)), "
            "th/tl and ph/pl the high and low parts of the time and of the period, q the "
            "quotient, p the reduced parameters, v the validated vector; each is one "
            "quantity of the algorithm, named as in its references",
            sites=_SOURCES + r":{p}(two_sum|two_prod|dd_add|tick_time|reduce_period|"
                             r"valid_tick|ref_\w+_ticks)"),
        Allowance(
            "the documented C API's argument names (x, u, t, F) in the checked wrappers, the "
            "row status s of their batch forms, and v (the vector), n, i and the flag ok in "
            "the validators and the range helpers", sites=_SOURCES + r":{p}(?!k_)\w+"),
    ),
    ("clang-tidy", "readability-function-cognitive-complexity"): (Allowance(
        "the nested_integral kernels (control function, its runtime-limit variant "
        "nested_integral_limited and fused stage): the three nested "
        "saturations of the four-integrator chain and the anti-windup switch (z' = e1 only "
        "while the voltage is not clipped) are printed from the derivation as branches of "
        "one straight-line expression graph; splitting them into functions would put the "
        "generator's structure, not the law's, into the C, and the parity tests check the "
        "kernel against the derivation branch by branch",
        sites=_SOURCES + r":{p}k_(?:stage_)?nested_integral(?:_limited)?"),),
    ("clang-tidy", "readability-magic-numbers"): (
        Allowance(
            "the numeric constants of the kernels are coefficients of the derived expressions "
            "(e.g. 0.5, -2, the Bezier polynomial's 126, 420, ...), printed where the "
            "derivation has them; naming each would only add indirection. Thresholds are "
            "named macros (SIN_MIN, P_MIN)", sites=_SOURCES + r":{p}k_\w+"),
        Allowance(
            "not a coefficient: the validator's constant of the declared rule alpha*K >= "
            "2*beta*(1 - rel_tol) with the relative tolerance substituted, "
            f"`(v[0] * v[1]) >= ({2 * (1 - _TOL['double'])!r} * v[2])` (2 (1 - "
            f"{_TOL['double']:g})) in double and {2 * (1 - _TOL['float']):.7g}f (2 (1 - "
            f"{_TOL['float']:g})) in float; the tolerance is declared once "
            "(spec/vectors.py REL_TOL_VALUE)", sites=_SOURCES + r":{p}valid_nested"),
        Allowance(
            "not a coefficient: the factor 2 of the strict level conditions alpha*K > 2*beta "
            "and beta > 2*gamma declared by the nested_integral gains (Teel's construction "
            "needs them strict, so no tolerance is applied)",
            sites=_SOURCES + r":{p}valid_nested_integral", line=r"> \(2\.0f? \* v\[[23]\]\)"),
        Allowance(
            "indices into the validated vector (v[3] = m ... v[5] = r) in the checks of the "
            "derived constants alpha1, alpha2 printed from the declarations; the fields' "
            "order is the documented C layout", sites=_SOURCES + r":{p}valid_plant"),
        Allowance(
            "the constants of the double-float arithmetic of the *_ticks entry points: the "
            "split bound T_MAX / 2^14 (float) or / 2^28 (double) under which Veltkamp's split "
            "cannot overflow, 2^23 (below it a quotient is truncated to an integer, above it "
            "it is one), 2 (the reduced time must lie within two periods) and the constant C "
            "of the declared period C / v as the two numbers hi + lo (2 pi: 6.2831855f and "
            "-1.7484555e-07f), printed from the reference's declaration (references.py)",
            sites=_SOURCES + r":{p}(two_prod|reduce_period|ref_\w+_ticks)"),
        Allowance(
            "the length of the kernel's buffer (outputs and the aux values the checks use: "
            "5, 6, 11), computed per function by the generator, in the checked wrappers' "
            "output copy and finiteness test", sites=_SOURCES + r":{p}(?!k_|valid_)\w+"),
    ),
    ("clang-tidy", "bugprone-easily-swappable-parameters"): (Allowance(
        "the error-free transformations of the *_ticks entry points return their two results "
        "(s, e) or (p, e) through two pointers of the same type, in the order of the "
        "published algorithms (the high part first); they are static and called only by "
        "the generated code", sites=_SOURCES + r":{p}(two_sum|two_prod)"), Allowance(
        "the API is plain arrays in a documented order by design (README, maglev.h: "
        "`int maglev_NAME(const T *in..., T *out)`); each argument has its own documented "
        "length macro; changing it to structs would change the ABI the bindings, the "
        "simulator and users rely on; the static kernels maglev[f]_k_NAME take the argument list "
        "of the function they evaluate", sites=_SOURCES + r":{p}\w+"),),
    ("clang-tidy", "readability-uppercase-literal-suffix"): (Allowance(
        "style only: C99 accepts 'f' and 'F'; MISRA C:2012 rule 7.3 and CERT DCL16-C concern "
        "the lowercase 'l' suffix, which the generator never emits", sites=_SOURCES + r":.*"),),
}

#: (tool, rule) -> the generator change that removes the finding (see docs/EMBEDDED.md)
GENERATOR_CHANGES = {
    ("cppcheck", "misra-c2012-12.3"): "G1",
    ("clang-tidy", "readability-isolate-declaration"): "G1",
    ("cppcheck", "misra-c2012-5.9"): "G2",
    ("cppcheck", "misra-c2012-12.1"): "G3",
    ("cppcheck", "misra-c2012-2.2"): "G4",
    ("cppcheck", "misra-c2012-15.5"): "G5",
}

#: our one-line summaries of the MISRA C:2012 rules that appear (not the rule texts)
MISRA_RULES = {
    "2.2": "no dead code (an operation whose removal would not change behaviour)",
    "2.5": "a project should not contain unused macro definitions",
    "5.9": "identifiers with internal linkage should be unique across translation units",
    "8.7": "functions referenced in one translation unit only should not have external linkage",
    "12.1": "operator precedence should be made explicit with parentheses",
    "12.3": "the comma operator should not be used (cppcheck also flags declarations "
            "`T a, b;`)",
    "15.5": "a function should have a single point of exit at the end",
    "20.7": "expressions resulting from the expansion of macro parameters shall be enclosed "
            "in parentheses",
}


_FUNC = re.compile(r"^(?:static\s+)?(?:inline\s+)?(?:int|long|void|double|float)\s+(\w+)\(")
_MACRO = re.compile(r"^#\s*define\s+(\w+)")


def site_of(lines: list[str], line: int) -> str:
    """Stable name of where line ``line`` (1-based) of a file is: the C function whose
    definition encloses it, the macro it defines, or ``file scope``.

    Line numbers churn with every generator change; the enclosing function (``maglev_k_h_p``,
    ``maglevf_valid_nested``...) does not.
    """
    if 0 < line <= len(lines):
        m = _MACRO.match(lines[line - 1])
        if m:
            return f"#define {m.group(1)}"
    for i in range(min(line, len(lines)) - 1, -1, -1):
        m = _FUNC.match(lines[i])
        if m:
            return m.group(1)
        if lines[i].startswith("}") and i < line - 1:
            break
    return "file scope"


@dataclass
class Finding:
    tool: str
    rule: str
    file: str
    line: int
    message: str
    text: str = ""  # the source line (filled by run_static_analysis)
    function: str = ""  # enclosing function / macro (filled by run_static_analysis)

    @property
    def site(self) -> str:
        """``file:function``: the allow-list's key of where the finding is."""
        return f"{self.file}:{self.function}"

    allowance: Allowance | None = None  # set by explain(): the allowance that covers it

    @property
    def key(self):
        return (self.tool, self.rule)

    @property
    def allowed(self) -> bool:
        """Covered by an allowance of its (tool, rule) at a site whose count is pinned."""
        return self.allowance is not None


@dataclass
class AnalysisResult:
    findings: list[Finding] = field(default_factory=list)
    versions: dict = field(default_factory=dict)
    skipped: dict = field(default_factory=dict)  # tool -> reason
    pin_errors: list = field(default_factory=list)  # sites whose count is not the pinned one

    def explain(self, pinned: dict | None = None) -> None:
        """Mark each finding covered by an allowance at a site with the pinned count.

        Parameters
        ----------
        pinned : dict, optional
            ``{(tool, rule): {site: count}}`` (default :data:`.static_pins.PINNED`).
        """
        from .static_pins import PINNED

        pinned = PINNED if pinned is None else pinned
        self.pin_errors = []
        at: dict = {}
        for f in self.findings:
            at.setdefault((f.key, f.site), []).append(f)
        for (key, site), fs in sorted(at.items()):
            want = pinned.get(key, {}).get(site)
            ok = want == len(fs)
            if want is not None and not ok:
                self.pin_errors.append(f"{key[0]} {key[1]} at {site}: {len(fs)} findings, "
                                       f"{want} pinned")
            for f in fs:
                f.allowance = next((a for a in ALLOWED.get(key, ()) if a.covers(f)), None) \
                    if ok else None
        for key, sites in pinned.items():
            for site in sites:
                if (key, site) not in at:
                    self.pin_errors.append(f"{key[0]} {key[1]} at {site}: 0 findings, "
                                           f"{sites[site]} pinned (lower the pin)")

    def by_rule(self) -> dict:
        out: dict = {}
        for f in self.findings:
            out.setdefault(f.key, []).append(f)
        return out

    @property
    def unexplained(self) -> list[Finding]:
        return [f for f in self.findings if not f.allowed]

    @property
    def passed(self) -> bool:
        return not self.unexplained and not self.skipped and not self.pin_errors


def _cppcheck(srcs: list[Path], g: Path, out: Path, res: AnalysisResult) -> None:
    exe = tool("cppcheck")
    res.versions["cppcheck"] = run([exe, "--version"]).stdout.strip()
    p = run([exe, "--enable=all", "--inconclusive", "--std=c99", "--language=c", "--addon=misra",
             "--suppress=missingIncludeSystem", f"--cppcheck-build-dir={out}", f"-I{g}",
             "--template={file}:{line}:{severity}:{id}:{message}", *srcs],
            timeout=600, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"cppcheck failed ({p.returncode}): {p.stderr[-2000:]}")
    for ln in p.stderr.splitlines():
        m = re.match(r"^(.+?):(\d+):(\w+):([\w.\-]+):(.*)$", ln)
        if m and m.group(3) != "information":
            rule, msg = m.group(4), m.group(5).strip()
            if rule.startswith("misra-c2012-") and "rule-texts" in msg:
                msg = f"MISRA C:2012 {rule[12:]}: {MISRA_RULES.get(rule[12:], 'see the rule')}"
            res.findings.append(Finding("cppcheck", rule, Path(m.group(1)).name,
                                        int(m.group(2)), msg))
        elif m is None and ("error" in ln.lower() or "bailing out" in ln.lower()):
            res.findings.append(Finding("cppcheck", "tool-error", "", 0, ln))


_WARN = re.compile(r"^(.+?):(\d+):\d+: (warning|error): (.*?)(?: \[([^\]]+)\])?$")


def _gcc_analyzer(srcs: list[Path], g: Path, res: AnalysisResult) -> None:
    gcc = tool("gcc")
    res.versions["gcc -fanalyzer"] = run([gcc, "--version"]).stdout.splitlines()[0]
    for s in srcs:
        p = run([gcc, *FLOAT_STRICT, "-Wno-error", "-O2", "-fanalyzer", f"-I{g}", "-c", s, "-o",
                 "/dev/null"], timeout=600, check=False)
        for ln in p.stderr.splitlines():
            m = _WARN.match(ln)
            if m:
                res.findings.append(Finding("gcc -fanalyzer", m.group(5) or m.group(3),
                                            Path(m.group(1)).name, int(m.group(2)), m.group(4)))
        if p.returncode != 0 and not any(f.tool == "gcc -fanalyzer" for f in res.findings):
            res.findings.append(Finding("gcc -fanalyzer", "tool-error", s.name, 0, p.stderr[-500:]))


def _clang_tidy(srcs: list[Path], g: Path, res: AnalysisResult) -> None:
    exe = tool("clang-tidy", "clang-tidy-14")
    res.versions["clang-tidy"] = " ".join(run([exe, "--version"]).stdout.split()[:4])
    p = run([exe, f"-checks={CLANG_TIDY_CHECKS}", "--quiet", *srcs, "--", "-std=c99",
             f"-I{g}"], timeout=600, check=False)
    seen = set()
    for ln in p.stdout.splitlines():
        m = _WARN.match(ln)
        if m:
            f = Finding("clang-tidy", m.group(5) or "clang-diagnostic", Path(m.group(1)).name,
                        int(m.group(2)), m.group(4))
            k = (f.rule, f.file, f.line, f.message)
            if k not in seen:
                seen.add(k)
                res.findings.append(f)


def _clang_weverything(srcs: list[Path], g: Path, res: AnalysisResult) -> None:
    cc = shutil.which("clang") or shutil.which("clang-14")
    if cc is None:
        res.skipped["clang -Weverything"] = "clang not installed"
        return
    res.versions["clang -Weverything"] = run([cc, "--version"]).stdout.splitlines()[0]
    for s in srcs:
        p = run([cc, "-std=c99", "-pedantic", "-Weverything", "-Wno-declaration-after-statement",
                 f"-I{g}", "-c", s, "-o", "/dev/null"], timeout=300, check=False)
        for ln in p.stderr.splitlines():
            m = _WARN.match(ln)
            if m:
                res.findings.append(Finding("clang -Weverything", m.group(5) or m.group(3),
                                            Path(m.group(1)).name, int(m.group(2)), m.group(4)))


def run_static_analysis(source_dir: Path | None = None, base: Path | None = None
                        ) -> AnalysisResult:
    """Run every analyser on the default plant's ``maglev.c`` and ``maglev_f32.c``."""
    srcs = analysed_sources(source_dir)
    g = srcs[0].parent
    out = build_dir("static_analysis", base)
    res = AnalysisResult()
    _cppcheck(srcs, g, out, res)
    _gcc_analyzer(srcs, g, res)
    _clang_tidy(srcs, g, res)
    _clang_weverything(srcs, g, res)
    lines: dict = {}
    for f in res.findings:
        if f.file and f.line > 0:
            if f.file not in lines:
                p = g / f.file
                lines[f.file] = p.read_text().splitlines() if p.exists() else []
            if f.line <= len(lines[f.file]):
                f.text = lines[f.file][f.line - 1]
            f.function = site_of(lines[f.file], f.line)
    res.explain()
    return res
