"""The deviation table of the static analysis: findings accepted by rule and generator
construct, each argued once (``static_deviations.json``, data, not code).

An entry names a (tool, rule), the *construct* of the generated C it applies to -- a
family of functions or macros the generator emits (``site``: a regular expression the
finding's ``file:function`` must match in full) and optionally a code shape (``line``: a
regular expression the source line must contain; ``message``: one the analyser's message
must contain) -- and the *reason* that is true of every instance of that construct.  The
patterns are written with placeholders expanded from the analysed tree's manifest, so a
new controller or reference (new functions of the same constructs) needs no new entry:

* ``{stem}`` the default plant's file stem; ``{p}`` its function prefixes, ``{P}`` its
  macro prefixes (double and float);
* ``{fn}`` any public function of the manifest, ``{tick}`` any tick-count entry point,
  ``{ref}`` any reference, ``{kind}`` any argument kind (vector) of the header.

A finding is accepted by the first entry (in table order) that matches it.  The check
fails on a finding no entry accepts, on an entry that accepts nothing (stale), and on an
entry whose reason is still the placeholder (:data:`PLACEHOLDER`): the update command
(``python -m maglev_sym embedded static-analysis --update-deviations``) keeps the argued
entries, drops the stale ones and adds one placeholder entry per new construct, but
never writes an argument.  Rules listed under ``generator_changes`` are defects to fix
in ``maglev_sym/codegen`` (docs/EMBEDDED.md, section 8): never accepted, never proposed.
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path

from ..files.atomic_io import atomic_write_text
from ..plants import plants
from ..references import TICK
from ..runtime.bindings import manifest_path
from . import api
from .toolchain import EMBEDDED_DIR

__all__ = ["TABLE", "PLACEHOLDER", "Deviation", "Table", "load_table", "vocabulary",
           "assign", "propose", "updated_table", "write_table", "site_pattern"]

#: the deviation table (data)
TABLE = EMBEDDED_DIR / "static_deviations.json"
#: how a reason that no human has written yet starts (the check rejects it)
PLACEHOLDER = "TODO"


@dataclass(frozen=True)
class Deviation:
    """One accepted (tool, rule) on one generator construct, argued once."""

    tool: str
    rule: str
    construct: str
    site: str
    reason: str
    line: str | None = None
    message: str | None = None

    @property
    def argued(self) -> bool:
        """A human wrote the reason (it is not the update command's placeholder)."""
        return not self.reason.startswith(PLACEHOLDER) and len(self.reason) > 40

    def covers(self, f, vocab: dict) -> bool:
        """The finding ``f`` is an instance of this construct."""
        if (f.tool, f.rule) != (self.tool, self.rule):
            return False
        if re.fullmatch(_expand(self.site, vocab), f.site) is None:
            return False
        if self.line is not None and re.search(_expand(self.line, vocab), f.text) is None:
            return False
        return self.message is None or re.search(_expand(self.message, vocab),
                                                 f.message) is not None


@dataclass(frozen=True)
class Table:
    """The parsed ``static_deviations.json``."""

    deviations: tuple[Deviation, ...]
    generator_changes: dict  # (tool, rule) -> change id (G1 ...)
    misra_rules: dict  # MISRA rule number -> our one-line summary
    about: str = ""


def _alt(names) -> str:
    return "(?:" + "|".join(re.escape(n) for n in sorted(set(names), key=lambda s: (-len(s), s))) \
        + ")"


def vocabulary(source_dir: Path | None = None) -> dict:
    """The placeholders' regular expressions for the tree in ``source_dir``: the names of
    every plant whose files are there (the analysed sources are every plant's API)."""
    words: dict[str, set] = {k: set() for k in ("stem", "p", "P", "fn", "tick", "ref", "kind")}
    for pl in plants().values():
        path = manifest_path(api.generated(source_dir), pl)
        if not path.is_file():
            continue
        m = json.loads(path.read_text())
        pre, fpre = m["prefix"], m["float_prefix"]
        words["stem"].add(pl.file_stem)
        words["p"] |= {pre, fpre}
        words["P"] |= {pl.macro_prefix, fpre.upper()}
        words["fn"] |= {f["name"][len(pre):] for f in m["functions"]}
        words["tick"] |= {f["name"].removeprefix(pre) for f in m.get("tick_functions", [])}
        words["ref"] |= {r["name"] for r in m["references"]}
        words["kind"] |= {*m["vectors"], TICK.name}
    words["tick"] = words["tick"] or {"(none)"}
    return {k: _alt(v) for k, v in words.items()}


def _expand(pattern: str, vocab: dict) -> str:
    return re.sub(r"\{(\w+)\}", lambda mm: vocab[mm.group(1)], pattern)


@cache
def _parse(text: str) -> Table:
    d = json.loads(text)
    devs = tuple(Deviation(**e) for e in d["deviations"])
    changes = {(c["tool"], c["rule"]): c["change"] for c in d["generator_changes"]}
    return Table(devs, changes, dict(d["misra_rules"]), d.get("about", ""))


def load_table(path: Path | None = None) -> Table:
    """The deviation table (default :data:`TABLE`)."""
    return _parse(Path(path or TABLE).read_text())


def assign(findings, table: Table, vocab: dict) -> list[Deviation]:
    """Set ``f.deviation`` of every finding to the first entry that covers it (None if none,
    or if its rule is a requested generator change); return the stale entries."""
    return [table.deviations[i] for i in _assign(findings, table, vocab)]


def _assign(findings, table: Table, vocab: dict) -> list[int]:
    used = set()
    for f in findings:
        f.deviation = None
        if (f.tool, f.rule) in table.generator_changes or f.rule == "tool-error":
            continue
        for i, d in enumerate(table.deviations):
            if d.covers(f, vocab):
                f.deviation = d
                used.add(i)
                break
    return [i for i in range(len(table.deviations)) if i not in used]


def _file_pattern(name: str, stem: str) -> str:
    for suffix in (".c", ".h"):
        if name in (f"{stem}{suffix}", f"{stem}_f32{suffix}"):
            return "{stem}(?:_f32)?" + re.escape(suffix)
    return re.escape(name)


def _name_pattern(rest: str, names: dict) -> str:
    """``rest`` (a name without its prefix) as a construct: a family of the manifest."""
    fns, kinds = names["fn"], names["kind"]
    if rest in fns:
        return "(?:{fn})"
    if rest.startswith("k_ref_") and rest[6:] in names["ref"]:
        return "k_ref_(?:{ref})"
    if rest.startswith("k_") and rest[2:] in fns:
        return "k_(?:{fn})"
    if rest.endswith("_batch") and rest[:-6] in fns:
        return "(?:{fn})_batch"
    if rest in names["tick"]:
        return "(?:{tick})"
    for head in ("valid_", "LEN_", "DEFAULT_"):
        if rest.startswith(head) and rest[len(head):] in kinds:
            return head + "(?:{kind})"
    return re.escape(rest)


def site_pattern(f, source_dir: Path | None = None) -> str:
    """The construct of a finding's site: its file and function (or macro) family."""
    pl, m = api.plant(), api.manifest(source_dir)
    names = {"fn": set(api.function_names(source_dir)), "ref": set(api.reference_kinds(source_dir)),
             "tick": set(api.tick_function_names(source_dir)),
             "kind": {*api.vector_kinds(source_dir), TICK.name}}
    file_pat = _file_pattern(f.file, pl.file_stem)
    fn = f.function
    if fn.startswith("#define "):
        macro = fn[len("#define "):]
        for pre in (pl.macro_prefix, m["float_prefix"].upper()):
            if macro.startswith(pre):
                return f"{file_pat}:#define {{P}}{_name_pattern(macro[len(pre):], names)}"
        return f"{file_pat}:{re.escape(fn)}"
    for pre in (m["prefix"], m["float_prefix"]):
        if fn.startswith(pre):
            return f"{file_pat}:{{p}}{_name_pattern(fn[len(pre):], names)}"
    return f"{file_pat}:{re.escape(fn)}"


def propose(findings, table: Table, source_dir: Path | None = None) -> list[Deviation]:
    """One placeholder entry per (tool, rule, construct) of the findings no entry accepts
    (requested generator changes and tool errors excluded): to be argued by a human."""
    out: dict = {}
    for f in findings:
        if f.deviation is not None or (f.tool, f.rule) in table.generator_changes \
                or f.rule == "tool-error":
            continue
        site = site_pattern(f, source_dir)
        out.setdefault((f.tool, f.rule, site), Deviation(
            f.tool, f.rule, f"{PLACEHOLDER}: name the construct (e.g. {f.site})", site,
            f"{PLACEHOLDER}: argue why {f.rule} is not a defect in this construct "
            f"(e.g. {f.file}:{f.line}: {f.message[:80]})"))
    return list(out.values())


def updated_table(findings, table: Table, source_dir: Path | None = None
                  ) -> tuple[Table, list[Deviation], list[Deviation]]:
    """(new table, dropped stale entries, added placeholders): the entries that accept a
    finding, in their order, then the proposals for the findings none accepts."""
    stale = set(_assign(findings, table, vocabulary(source_dir)))
    added = propose(findings, table, source_dir)
    kept = tuple(d for i, d in enumerate(table.deviations) if i not in stale)
    return Table(kept + tuple(added), table.generator_changes, table.misra_rules,
                 table.about), [table.deviations[i] for i in sorted(stale)], added


def write_table(table: Table, path: Path | None = None) -> Path:
    """Write the table as JSON (one stable layout: a rerun writes the same bytes)."""
    devs = [{k: v for k, v in asdict(d).items() if v is not None} for d in table.deviations]
    d = {"about": table.about, "deviations": devs,
         "generator_changes": [{"tool": t, "rule": r, "change": c}
                               for (t, r), c in table.generator_changes.items()],
         "misra_rules": table.misra_rules}
    return atomic_write_text(Path(path or TABLE), json.dumps(d, indent=1, ensure_ascii=False)
                             + "\n")
