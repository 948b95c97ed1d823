"""The MISRA C:2012 compliance matrix of the generated API, from a static-analysis run.

Every guideline of MISRA C:2012 with Amendment 2 (17 directives, 158 rules, listed here
by number only: the texts are the standard's) gets one status:

* **deviation**: the analysis found instances, each accepted by an argued entry of the
  deviation table (``static_deviations.json``), whose construct and reason are quoted;
* **not accepted**: instances no argued entry accepts (the analysis fails);
* **compliant**: a tool checks the rule (cppcheck's MISRA addon, cppcheck itself, or
  :mod:`.misra_scan`) and found nothing in any analysed file;
* **not checked by a tool**: nothing here checks it (the directives, and the rules the
  addon does not implement); an auditor reviews those by hand.

"Checked" means the tool implements a check of that rule number; a tool may check a rule
only in part (cppcheck 2.10's addon checks rule 10.3 on assignments, not on ``return``:
the scan covers that part).  The matrix is written by ``maglev-sym embedded
static-analysis --matrix docs/MISRA.md`` (``make static-analysis``), and
tests/test_embedded_static.py checks that docs/MISRA.md is the one of a fresh run.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from .misra_scan import TOOL as SCAN

__all__ = ["RULES", "DIRECTIVES", "addon_rules", "matrix", "render"]

#: rules per chapter of MISRA C:2012 with Amendments 1 and 2
_RULES_PER_CHAPTER = {1: 4, 2: 7, 3: 2, 4: 2, 5: 9, 6: 2, 7: 4, 8: 14, 9: 5, 10: 8, 11: 9,
                      12: 5, 13: 6, 14: 4, 15: 7, 16: 7, 17: 8, 18: 8, 19: 2, 20: 14, 21: 21,
                      22: 10}
RULES = tuple(f"{c}.{i}" for c, n in _RULES_PER_CHAPTER.items() for i in range(1, n + 1))
DIRECTIVES = ("1.1", "2.1", "3.1", *(f"4.{i}" for i in range(1, 15)))
#: the rules the scan checks (the addon's check of them does not reach these constructs)
SCAN_RULES = ("5.1", "10.3")
#: rules checked by every build of the generated C: ISO C99 without extensions, constraint
#: violations and warnings as errors (runtime/build.py STRICT_FLAGS)
STRICT_COMPILE = "gcc -std=c99 -pedantic -Werror (every build)"
COMPILE_RULES = ("1.1", "1.2")

_ADDON_DIRS = ("/usr/lib/x86_64-linux-gnu/cppcheck/addons", "/usr/lib/cppcheck/addons",
               "/usr/share/cppcheck/addons", "/usr/local/share/Cppcheck/addons")


def _addon_source() -> str | None:
    exe = shutil.which("cppcheck")
    dirs = list(_ADDON_DIRS)
    if exe:
        dirs.insert(0, str(Path(exe).resolve().parent.parent / "share" / "cppcheck" / "addons"))
    for d in dirs:
        p = Path(d) / "misra.py"
        if p.is_file():
            return p.read_text()
    return None


def addon_rules() -> tuple[set, set]:
    """``(rules cppcheck's MISRA addon implements, rules cppcheck itself maps to MISRA)``,
    read from the installed addon (``def misra_X_Y`` and its ``getCppcheckRules``)."""
    src = _addon_source()
    if src is None:
        return set(), set()
    addon = {f"{a}.{b}" for a, b in re.findall(r"def misra_(\d+)_(\d+)\(", src)}
    m = re.search(r"def getCppcheckRules\(\):.*?return \[(.*?)\]", src, re.S)
    core = set(re.findall(r"'(\d+\.\d+)'", m.group(1))) if m else set()
    return addon, core


def matrix(res) -> list[dict]:
    """One row per guideline: ``id``, ``status``, ``checked_by``, ``findings``, ``notes``
    (from an :class:`~.static_analysis.AnalysisResult` of every plant's API)."""
    addon, core = addon_rules()
    found: dict[str, list] = {}
    for f in res.findings:
        m = re.fullmatch(r"misra-c2012-(\d+\.\d+)", f.rule)
        if m:
            found.setdefault(m.group(1), []).append(f)
    rows = [{"id": f"Dir {d}", "status": "not checked by a tool", "checked_by": "-",
             "findings": 0, "notes": ""} for d in DIRECTIVES]
    for r in RULES:
        by = [name for name, rules in (("cppcheck MISRA addon", addon), ("cppcheck", core),
                                       (SCAN, SCAN_RULES), (STRICT_COMPILE, COMPILE_RULES))
              if r in rules]
        fs = found.get(r, [])
        notes = sorted({f"{f.deviation.construct}: {f.deviation.reason}" for f in fs
                        if f.accepted})
        if fs and all(f.accepted for f in fs):
            status = "deviation"
        elif fs:
            status = "not accepted"
        else:
            status = "compliant" if by else "not checked by a tool"
        rows.append({"id": f"Rule {r}", "status": status, "checked_by": ", ".join(by) or "-",
                     "findings": len(fs), "notes": " / ".join(notes)})
    return rows


def render(res) -> str:
    """docs/MISRA.md: the matrix of ``res`` with its counts and the analysed files."""
    rows = matrix(res)
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    files = sorted({f.file for f in res.findings if f.file.endswith(".c")})
    tools = ", ".join(f"{k} ({v})" for k, v in sorted(res.versions.items()))
    lines = [
        "# MISRA C:2012 compliance matrix of the generated API",
        "",
        "<!-- Generated by `maglev-sym embedded static-analysis --matrix docs/MISRA.md` "
        "(make static-analysis) -- do not edit. tests/test_embedded_static.py fails when "
        "it is stale. -->",
        "",
        f"Analysed: every plant's double and float API and firmware API ({', '.join(files)}, "
        "with their headers), the C that goes into firmware (the firmware API's double file "
        "also holds the host-only plant advance of the simulated rig); the simulators and the "
        f"CasADi ABI files are host-only and not analysed. Tools: {tools}. Guidelines: MISRA C:2012 with "
        f"Amendment 2, {len(DIRECTIVES)} directives and {len(RULES)} rules, by number "
        "(the texts are the standard's; `maglev_sym/embedded/static_deviations.json` has "
        "our one-line summaries of the rules that have findings).",
        "",
        "Totals: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ".",
        "",
        "Statuses: *compliant*: a tool checks the rule and found nothing (a tool may check "
        "a rule only in part: cppcheck's addon checks 10.3 on assignments, the scan "
        "`maglev_sym/embedded/misra_scan.py` on `return`); *deviation*: every instance is "
        "accepted by the argued entry quoted (by rule and generator construct); *not "
        "checked by a tool*: reviewed by hand, if at all, outside this project.",
        "",
        "| guideline | status | checked by | findings | deviation: construct and reason |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        note = row["notes"].replace("|", "\\|")
        lines.append(f"| {row['id']} | {row['status']} | {row['checked_by']} | "
                     f"{row['findings']} | {note} |")
    return "\n".join(lines) + "\n"
