"""Two MISRA C:2012 rules that cppcheck 2.10's addon does not check here, scanned directly.

* **Rule 10.3** (an expression is not assigned to an object of a different essential type
  category): the addon checks assignments but not ``return`` expressions, so a function
  returning ``int`` could return an essentially Boolean expression (``return a && b;``)
  unseen.  The scan reports every ``return`` of a function returning ``int`` or ``long``
  whose expression is Boolean at its top level (a relational, equality or logical
  operator outside parentheses and not under a ``?:``).  The generator returns
  ``(condition) ? 1 : 0`` instead.
* **Rule 5.1** (external identifiers shall be distinct): C99 guarantees 31 significant
  initial characters of an external identifier; the scan reports every pair of functions
  declared in a header (external linkage) whose first 31 characters are equal.

The findings go through the deviation table like every analyser's (tool name
:data:`TOOL`).
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["TOOL", "SIGNIFICANT", "scan", "boolean_returns", "indistinct_externals"]

TOOL = "maglev scan"
#: significant initial characters of an external identifier that C99 guarantees (5.2.4.1)
SIGNIFICANT = 31

_INT_FUNC = re.compile(r"^(?:static\s+)?(?:inline\s+)?(?:int|long)\s+\w+\([^;]*$")
_RETURN = re.compile(r"\breturn\b([^;]*);", re.S)
_BOOLEAN_OPS = re.compile(r"&&|\|\||==|!=|<=|>=|(?<![-<>])[<>](?![<>=])|^\s*!(?!=)")
_DECL = re.compile(r"^(?:extern\s+)?(?:int|long|void|double|float)\s+(\w+)\(", re.M)


def _top_level(expr: str) -> str:
    """``expr`` with every parenthesised part removed, after its outer parentheses."""
    e = expr.strip()
    while e.startswith("(") and _closing(e, 0) == len(e) - 1:
        e = e[1:-1].strip()
    out, depth = [], 0
    for c in e:
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        elif depth == 0:
            out.append(c)
    return "".join(out)


def _closing(text: str, i: int) -> int:
    depth = 0
    for j in range(i, len(text)):
        depth += {"(": 1, ")": -1}.get(text[j], 0)
        if depth == 0:
            return j
    return -1


def _int_function_bodies(lines: list[str]):
    """``(first line number, body text)`` of each function returning int or long."""
    i = 0
    while i < len(lines):
        if _INT_FUNC.match(lines[i]) and not lines[i].rstrip().endswith(";"):
            start = i
            while i < len(lines) and not lines[i].startswith("}"):
                i += 1
            yield start + 1, "\n".join(lines[start:i + 1])
        i += 1


def boolean_returns(path: Path) -> list[tuple[int, str]]:
    """``(line, expression)`` of every Boolean ``return`` of an int function (rule 10.3)."""
    lines = Path(path).read_text().splitlines()
    out = []
    for first, body in _int_function_bodies(lines):
        for m in _RETURN.finditer(body):
            top = _top_level(m.group(1))
            if "?" not in top and _BOOLEAN_OPS.search(top):
                out.append((first + body[:m.start()].count("\n"), " ".join(m.group(1).split())))
    return out


def indistinct_externals(headers: list[Path]) -> list[tuple[str, int, str, str]]:
    """``(header, line, identifier, the earlier one)`` for each function declared in
    ``headers`` whose first :data:`SIGNIFICANT` characters equal an earlier one's (5.1)."""
    seen: dict[str, str] = {}
    out = []
    for h in headers:
        text = Path(h).read_text()
        for m in _DECL.finditer(text):
            name = m.group(1)
            key = name[:SIGNIFICANT]
            if key in seen and seen[key] != name:
                out.append((Path(h).name, text[:m.start()].count("\n") + 1, name, seen[key]))
            seen.setdefault(key, name)
    return out


def scan(sources: list[Path], headers: list[Path], finding) -> list:
    """The findings of both rules; ``finding(tool, rule, file, line, message)`` makes one."""
    out = []
    for s in sources:
        for line, expr in boolean_returns(s):
            out.append(finding(TOOL, "misra-c2012-10.3", Path(s).name, line,
                               f"an essentially Boolean expression returned as int: {expr}"))
    for h, line, name, other in indistinct_externals(headers):
        out.append(finding(TOOL, "misra-c2012-5.1", h, line,
                           f"external identifier {name} is not distinct from {other} in its "
                           f"first {SIGNIFICANT} characters"))
    return out
