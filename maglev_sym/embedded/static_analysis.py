"""Static analysis of the generated C: cppcheck (+ MISRA C:2012 addon), gcc -fanalyzer,
clang-tidy (including the clang static analyzer), clang -Weverything, and our scan of the
two MISRA rules the addon does not check here (:mod:`.misra_scan`: 10.3 on ``return``,
5.1).

The analysed files are every plant's API, ``<stem>.c`` and ``<stem>_f32.c`` (``maglev.c``,
``maglev_f32.c``, ``ball.c``, ``ball_f32.c``), and its firmware API, ``<stem>_fw.c`` and
``<stem>_fw_f32.c`` (docs/FIRMWARE_STEP.md), with their headers: the C that goes into
firmware (the firmware API's double file also holds the host-only plant advance of the
simulated rig).  The simulators and the CasADi ABI files are host-only and not analysed.  Every
finding is accepted by an entry of the deviation table (``static_deviations.json``,
:mod:`.static_deviations`: by rule and generator construct, argued once per construct)
or fails the run (``python -m
maglev_sym.embedded static-analysis`` exits 1); so does an entry that accepts nothing
(stale) or whose reason is still a placeholder.  Findings that *should* be fixed are never
accepted: the table's ``generator_changes`` names the change to ``maglev_sym.codegen`` that
removes each of them.

Each analyser's output is cached (:func:`.compile_cache.cached_command`) by its version,
its options and the bytes of the analysed sources and their headers: within a test run
(one cache folder) the analysis runs once, and ``make static-analysis`` reruns only what
changed.  cppcheck runs beside the other three (two threads).
"""

from __future__ import annotations

import re
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from . import api, misra_scan
from .compile_cache import cached_command
from .static_deviations import Deviation, Table, assign, load_table, vocabulary
from .toolchain import FLOAT_STRICT, build_dir, run, tool

__all__ = ["site_of", "CLANG_TIDY_CHECKS", "Finding", "AnalysisResult", "run_static_analysis",
           "analysed_sources", "explain", "ANALYSERS"]


def analysed_sources(source_dir: Path | None = None) -> list[Path]:
    """Every plant's double and float API and firmware API sources (``maglev.c``,
    ``maglev_f32.c``, ``maglev_fw.c``, ``maglev_fw_f32.c``, ``ball.c``...), the default
    plant's first."""
    return api.plant_api_sources(source_dir)


CLANG_TIDY_CHECKS = ",".join([
    "-*", "clang-analyzer-*", "bugprone-*", "cert-*", "misc-*", "performance-*",
    "portability-*", "readability-*", "concurrency-*"])

_FUNC = re.compile(r"^(?:static\s+)?(?:inline\s+)?(?:int|long|void|double|float|size_t)\s+(\w+)\(")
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
    deviation: Deviation | None = None  # set by explain(): the entry that accepts it

    @property
    def site(self) -> str:
        """``file:function``: what the deviation table's ``site`` patterns match."""
        return f"{self.file}:{self.function}"

    @property
    def key(self):
        return (self.tool, self.rule)

    @property
    def accepted(self) -> bool:
        """An argued entry of the deviation table accepts it."""
        return self.deviation is not None and self.deviation.argued


@dataclass
class AnalysisResult:
    findings: list[Finding] = field(default_factory=list)
    versions: dict = field(default_factory=dict)
    skipped: dict = field(default_factory=dict)  # tool -> reason
    stale: list = field(default_factory=list)  # entries of the table that accept nothing
    table: Table | None = None

    def by_rule(self) -> dict:
        out: dict = {}
        for f in self.findings:
            out.setdefault(f.key, []).append(f)
        return out

    @property
    def unexplained(self) -> list[Finding]:
        """Findings no argued entry accepts (placeholders do not count)."""
        return [f for f in self.findings if not f.accepted]

    @property
    def placeholders(self) -> list[Deviation]:
        """Entries of the table whose reason nobody has written yet."""
        return [] if self.table is None else [d for d in self.table.deviations if not d.argued]

    @property
    def passed(self) -> bool:
        return not (self.unexplained or self.skipped or self.stale or self.placeholders)


def explain(res: AnalysisResult, table: Table | None = None,
            source_dir: Path | None = None) -> AnalysisResult:
    """Accept ``res.findings`` by the deviation table (default: the package's) for the tree
    in ``source_dir``; record the stale entries."""
    res.table = table or load_table()
    res.stale = assign(res.findings, res.table, vocabulary(source_dir))
    return res


_WARN = re.compile(r"^(.+?):(\d+):\d+: (warning|error): (.*?)(?: \[([^\]]+)\])?$")
_CPPCHECK_OPTS = ["--enable=all", "--inconclusive", "--std=c99", "--language=c", "--addon=misra",
                  "--suppress=missingIncludeSystem",
                  "--template={file}:{line}:{severity}:{id}:{message}"]


def _cppcheck(srcs: list[Path], g: Path, out: Path, misra: dict):
    exe = tool("cppcheck")
    version = run([exe, "--version"]).stdout.strip()
    p = cached_command([exe, *_CPPCHECK_OPTS, f"--cppcheck-build-dir={out}", f"-I{g}", *srcs],
                       srcs, _CPPCHECK_OPTS, [g])
    if p.returncode != 0:
        raise RuntimeError(f"cppcheck failed ({p.returncode}): {p.stderr[-2000:]}")
    found = []
    for ln in p.stderr.splitlines():
        m = re.match(r"^(.+?):(\d+):(\w+):([\w.\-]+):(.*)$", ln)
        if m and m.group(3) != "information":
            rule, msg = m.group(4), m.group(5).strip()
            if rule.startswith("misra-c2012-") and "rule-texts" in msg:
                msg = f"MISRA C:2012 {rule[12:]}: {misra.get(rule[12:], 'see the rule')}"
            found.append(Finding("cppcheck", rule, Path(m.group(1)).name, int(m.group(2)), msg))
        elif m is None and ("error" in ln.lower() or "bailing out" in ln.lower()):
            found.append(Finding("cppcheck", "tool-error", "", 0, ln))
    return {"cppcheck": version}, found


def _warnings(name: str, text: str) -> list[Finding]:
    out = []
    for ln in text.splitlines():
        m = _WARN.match(ln)
        if m:
            out.append(Finding(name, m.group(5) or m.group(3), Path(m.group(1)).name,
                               int(m.group(2)), m.group(4)))
    return out


def _gcc_analyzer(srcs: list[Path], g: Path):
    gcc = tool("gcc")
    name = "gcc -fanalyzer"
    opts = [*FLOAT_STRICT, "-Wno-error", "-O2", "-fanalyzer"]
    found = []
    for s in srcs:
        p = cached_command([gcc, *opts, f"-I{g}", "-c", s, "-o", "/dev/null"], [s], opts, [g])
        found += _warnings(name, p.stderr)
        if p.returncode != 0 and not any(f.tool == name for f in found):
            found.append(Finding(name, "tool-error", s.name, 0, p.stderr[-500:]))
    return {name: run([gcc, "--version"]).stdout.splitlines()[0]}, found


def _clang_tidy(srcs: list[Path], g: Path):
    exe = tool("clang-tidy", "clang-tidy-14")
    opts = [f"-checks={CLANG_TIDY_CHECKS}", "--quiet", "--", "-std=c99"]
    found, seen = [], set()
    for s in srcs:
        p = cached_command([exe, *opts[:2], s, *opts[2:], f"-I{g}"], [s], opts, [g])
        for f in _warnings("clang-tidy", p.stdout):
            f.rule = f.rule if f.rule not in ("warning", "error") else "clang-diagnostic"
            k = (f.rule, f.file, f.line, f.message)
            if k not in seen:
                seen.add(k)
                found.append(f)
    return {"clang-tidy": " ".join(run([exe, "--version"]).stdout.split()[:4])}, found


def _clang_weverything(srcs: list[Path], g: Path):
    name = "clang -Weverything"
    cc = shutil.which("clang") or shutil.which("clang-14")
    if cc is None:
        return {}, [], {name: "clang not installed"}
    opts = ["-std=c99", "-pedantic", "-Weverything", "-Wno-declaration-after-statement"]
    found = []
    for s in srcs:
        p = cached_command([cc, *opts, f"-I{g}", "-c", s, "-o", "/dev/null"], [s], opts, [g])
        found += _warnings(name, p.stderr)
    return {name: run([cc, "--version"]).stdout.splitlines()[0]}, found, {}


def _locate(findings: list[Finding], g: Path) -> None:
    """Fill each finding's source line and enclosing function."""
    lines: dict = {}
    for f in findings:
        if f.file and f.line > 0:
            if f.file not in lines:
                p = g / f.file
                lines[f.file] = p.read_text().splitlines() if p.exists() else []
            if f.line <= len(lines[f.file]):
                f.text = lines[f.file][f.line - 1]
            f.function = site_of(lines[f.file], f.line)


def _misra_scan(srcs: list[Path]):
    """Rules 10.3 (return expressions) and 5.1 (the headers' external identifiers)."""
    headers = [s.with_suffix(".h") for s in srcs if s.with_suffix(".h").is_file()]
    return {misra_scan.TOOL: "maglev_sym.embedded.misra_scan"}, misra_scan.scan(
        srcs, headers, Finding)


#: the analysers, in the order of their findings and versions
ANALYSERS = ("cppcheck", "gcc -fanalyzer", "clang-tidy", "clang -Weverything",
             misra_scan.TOOL)


def run_static_analysis(source_dir: Path | None = None, base: Path | None = None,
                        table: Table | None = None, analysers=ANALYSERS) -> AnalysisResult:
    """Run the analysers (default: every one) on the default plant's ``maglev.c`` and
    ``maglev_f32.c`` (in ``source_dir``, default ``generated/``) and accept the findings by
    the deviation table; cppcheck runs beside the others."""
    srcs = analysed_sources(source_dir)
    g = srcs[0].parent
    out = build_dir("static_analysis", base)
    table = table or load_table()
    res = AnalysisResult()
    runners = {"gcc -fanalyzer": lambda: (*_gcc_analyzer(srcs, g), {}),
               "clang-tidy": lambda: (*_clang_tidy(srcs, g), {}),
               "clang -Weverything": lambda: _clang_weverything(srcs, g),
               misra_scan.TOOL: lambda: (*_misra_scan(srcs), {})}

    def others():
        parts = [runners[a]() for a in ANALYSERS if a in analysers and a in runners]
        return ({k: v for p in parts for k, v in p[0].items()}, [f for p in parts for f in p[1]],
                {k: v for p in parts for k, v in p[2].items()})

    with ThreadPoolExecutor(max_workers=2) as pool:
        cpp = pool.submit(_cppcheck, srcs, g, out, table.misra_rules) \
            if "cppcheck" in analysers else None
        rest = pool.submit(others)
        (v0, f0), (v, f, skipped) = (cpp.result() if cpp else ({}, [])), rest.result()
    res.versions, res.findings, res.skipped = {**v0, **v}, f0 + f, skipped
    _locate(res.findings, g)
    return explain(res, table, source_dir)
