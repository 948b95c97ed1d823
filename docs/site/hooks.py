"""MkDocs hook of the maglev_sym documentation site (``mkdocs build --strict``).

The site reuses the repository's own texts instead of copies of them:

* ``docs/*.md`` (errata, reproduction report, embedded checks, sweeps, benchmarks, ...)
  become pages; links and figure paths written for the repository (``figures/x.png``,
  ``../figures/x.png``, ``docs/ERRATA.md``, ``../shared/...``) are rewritten for the site,
  and the figures a page talks about are shown (``<img>``), not only named;
* ``figures/*.png`` are added as site files;
* sections of ``README.md`` are included into the site's own pages
  (``<!-- include: README.md § Heading -->``);
* the C API page is rendered from ``generated/maglev.h``, ``generated/maglev_sim.h``
  and ``generated/CMakeLists.txt`` (``<!-- maglev:c-api -->``);
* the API reference (mkdocstrings, numpydoc docstrings) has one page per public module
  of ``API_MODULES`` that exists (``MAGLEV_DOCS_NO_API=1``: none, for a quick preview).

Every source is optional: a missing document, figure, module or README section drops
out of the site (and the navigation, which is built here) instead of breaking the
strict build.  Nothing is written into the repository: all pages are virtual files.
"""

from __future__ import annotations

import ast
import logging
import os
import posixpath
import re
from dataclasses import dataclass, field
from pathlib import Path

from mkdocs.structure.files import File, Files

log = logging.getLogger("mkdocs.hooks.maglev_sym")

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Doc:
    """A repository document shown as a site page."""

    title: str
    source: str               # path relative to the repository root
    page: str                 # site path (src_uri)
    figures: tuple[str, ...] = ()   # extra figures/ globs shown at the end of the page
    intro: str = ""           # a sentence of the site's own before the document


@dataclass
class Section:
    title: str
    entries: list = field(default_factory=list)   # (title, page) or (title, Doc)


# ------------------------------------------------------------------ the site's content
#: the documents of docs/ (a missing one is skipped)
DOCS = {
    "errata": Doc("Errata", "docs/ERRATA.md", "errata.md",
                  ("fig02_rest_to_rest_tracking.png", "fig05_sine_tracking.png",
                   "fig08_initial_angles.png", "fig08b_initial_angles_equilibrium_current.png"),
                  "The simulations of the experiments the errata discuss are shown at the end "
                  "of this page; every figure is on the [Reproduction](reproduction.md) page."),
    "paper-check": Doc("Paper check", "docs/paper-check.md", "paper-check.md"),
    "reproduction": Doc("Reproduction", "docs/REPRODUCTION.md", "reproduction.md",
                        ("fig[0-9]*.png",)),
    "scaled": Doc("Scaled controller", "docs/SCALED_CONTROLLER.md", "scaled-controller.md"),
    "ball": Doc("Levitated ball", "docs/LEVITATED_BALL.md", "levitated-ball.md",
                ("ball_*.png",)),
    "extending": Doc("Extending", "docs/EXTENDING.md", "extending.md"),
    "embedded": Doc("Embedded checks", "docs/EMBEDDED.md", "embedded.md"),
    "sweeps": Doc("Sweeps", "docs/SWEEPS.md", "sweeps.md", ("sweep_*.png",)),
    "benchmarks": Doc("Benchmarks", "docs/BENCHMARKS.md", "benchmarks.md"),
    "interop": Doc("Interoperability", "docs/INTEROP.md", "interop.md"),
}

#: the public modules of the API reference: (module, title); a missing one is skipped.
#: "a|b": the first of the alternatives that exists (maglev_sym.sweeps became a shim of
#: the package maglev_sym.sweeps)
API_MODULES = [
    ("maglev_sym", "maglev_sym: simulate and the parameter types"),
    ("maglev_sym.runtime.simulation", "simulation"),
    ("maglev_sym.spec.vectors", "spec.vectors: parameter vectors"),
    ("maglev_sym.spec.status", "spec.status: status codes"),
    ("maglev_sym.plants", "plants"),
    ("maglev_sym.controllers", "controllers"),
    ("maglev_sym.references", "references"),
    ("maglev_sym.symbolic.flatness", "symbolic.flatness: the derivation"),
    ("maglev_sym.paper.names", "flatness: the beam balance under the paper's names"),
    ("maglev_sym.symbolic.equilibrium", "operating_point"),
    ("maglev_sym.studies.readings", "readings: the readings of Section 4"),
    ("maglev_sym.codegen", "codegen"),
    ("maglev_sym.runtime.build", "build"),
    ("maglev_sym.runtime.bindings", "bindings"),
    ("maglev_sym.sweeps|maglev_sym.sweeps", "sweeps (maglev_sym.sweeps is the same API)"),
    ("maglev_sym.runtime.interop", "interop"),
]

#: the navigation; a Doc entry whose source is missing is left out
NAV = [
    ("Home", "index.md"),
    ("Getting started", "getting-started.md"),
    Section("The controller", [("The derivation", "derivation.md"), DOCS["paper-check"],
                               DOCS["errata"], DOCS["scaled"]]),
    Section("Results", [DOCS["reproduction"], DOCS["sweeps"], DOCS["benchmarks"],
                        DOCS["ball"]]),
    Section("Using it", [("The C API", "c-api.md"), DOCS["embedded"], DOCS["interop"],
                         DOCS["extending"]]),
    ("API reference", "api/index.md"),     # its module pages are added by _api_nav
]


# ------------------------------------------------------------------ helpers
def _exists(doc: Doc) -> bool:
    return (ROOT / doc.source).is_file()


def extra_docs() -> list[Doc]:
    """docs/*.md that DOCS does not list (a new document): shown under "More"."""
    listed = {d.source for d in DOCS.values()}
    out = []
    for md in sorted((ROOT / "docs").glob("*.md")):
        source = f"docs/{md.name}"
        if source in listed:
            continue
        first = next((ln[2:].strip() for ln in md.read_text(encoding="utf-8").splitlines()
                      if ln.startswith("# ")), md.stem)
        title = re.split(r"[:(]", first)[0].strip() or md.stem
        out.append(Doc(title, source, "more/" + md.stem.lower().replace("_", "-") + ".md",
                       (md.stem.lower() + "*.png",)))
    return out


def all_docs() -> list[Doc]:
    return [d for d in DOCS.values() if _exists(d)] + extra_docs()


def _site_of_source() -> dict[str, str]:
    """Repository path -> site path, for every page and figure of the site."""
    out = {d.source: d.page for d in all_docs()}
    out["README.md"] = "index.md"
    for png in sorted((ROOT / "figures").glob("*.png")):
        out[f"figures/{png.name}"] = f"figures/{png.name}"
    return out


def _relative(target: str, page: str) -> str:
    """The relative URL of site file ``target`` seen from the page ``page``."""
    return posixpath.relpath(target, posixpath.dirname(page) or ".")


def _module_file(module: str) -> Path | None:
    base = ROOT.joinpath(*module.split("."))
    for p in (base / "__init__.py", base.with_suffix(".py")):
        if p.is_file():
            return p
    return None


def _module_summary(module: str) -> str:
    path = _module_file(module)
    try:
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) if path else None
    except SyntaxError:
        doc = None
    if not doc:
        return ""
    first = doc.strip().splitlines()[0]
    return re.sub(r":\w+:`~?([^`]+)`", lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", first)


def _api_modules() -> list[tuple[str, str]]:
    if os.environ.get("MAGLEV_DOCS_NO_API"):      # a quick preview without mkdocstrings
        return []
    out = []
    for names, title in API_MODULES:
        found = [m for m in names.split("|") if _module_file(m) is not None]
        if found:
            out.append((found[0], title))
        else:
            log.info("API reference: module %s is missing, left out", names)
    return out


def _api_page(module: str) -> str:
    return "api/" + module.replace(".", "-") + ".md"


_FENCE = re.compile(r"^\s*(```|~~~)")


def _outside_fences(text: str, fn) -> str:
    """Apply ``fn`` to the lines of ``text`` that are not inside fenced code blocks."""
    out, fence = [], None
    for line in text.splitlines(keepends=True):
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            out.append(line)
        elif fence is not None:
            if line.strip().startswith(fence):
                fence = None
            out.append(line)
        else:
            out.append(fn(line))
    return "".join(out)


_LINK = re.compile(r"(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(([^()\s]+)(\s+\"[^\"]*\")?\)")
_CODE_PATH = re.compile(r"(?<![\[`])`((?:\.\./)?(?:docs/|figures/)?[\w.-]+\.(?:md|png))`(?!\])")


def _resolve(target: str, source: str, site_of: dict[str, str]) -> str | None:
    """The repository path a link in ``source`` points to, if the site has it.

    Relative to the source's folder first; then relative to the repository root, since
    the documents often name files from there (``docs/ERRATA.md`` inside docs/).
    """
    path, _, anchor = target.partition("#")
    candidates = [posixpath.normpath(posixpath.join(posixpath.dirname(source), path)),
                  posixpath.normpath(path)]
    if path.startswith("../"):
        candidates.append(posixpath.normpath(path[3:]))
    if path.endswith(".png") and "/" not in path:      # a figure named by its file name
        candidates.append("figures/" + path)
    for c in candidates:
        if c in site_of:
            return c + ("#" + anchor if anchor else "")
    return None


def _figure_anchor(name: str) -> str:
    return "figure-" + re.sub(r"[^\w-]", "-", Path(name).stem)


def _caption(name: str) -> str:
    """``fig08b_initial_angles.png`` -> ``Fig. 8b: initial angles``."""
    stem = Path(name).stem
    m = re.match(r"fig0*(\d+[a-z]?)_(.*)", stem)
    if m:
        return f"Fig. {m.group(1)}: {m.group(2).replace('_', ' ')}"
    return stem.replace("_", " ").capitalize()


def rewrite(text: str, source: str, page: str, site_of: dict[str, str]) -> tuple[str, list[str]]:
    """Rewrite the links of repository document ``source`` for site page ``page``.

    Returns the new text and the figures the text names without showing them.
    """
    named: list[str] = []

    def link(m: re.Match) -> str:
        bang, label, target, title = m.group(1), m.group(2), m.group(3), m.group(4) or ""
        if re.match(r"^[a-z][a-z0-9+.-]*:|^#|^/", target):      # URL, anchor, absolute
            return m.group(0)
        hit = _resolve(target, source, site_of)
        if hit is not None:
            path, _, anchor = hit.partition("#")
            url = _relative(site_of[path], page) + ("#" + anchor if anchor else "")
            return f"{bang}[{label}]({url}{title})"
        # not on the site (a source file, ../shared/paper, ...): keep the words, name the
        # file from the repository root, drop the link
        path = posixpath.normpath(posixpath.join(posixpath.dirname(source),
                                                 target.partition("#")[0]))
        plain = label.strip("`")
        if bang:
            return f"`{path}`"
        return f"`{plain}`" if plain in (target, path) else f"{label} (`{path}`)"

    def code_path(m: re.Match) -> str:
        hit = _resolve(m.group(1), source, site_of)
        if hit is None:
            return m.group(0)
        site = site_of[hit]
        if site.startswith("figures/"):
            named.append(Path(site).name)
            return f"[`{m.group(1)}`](#{_figure_anchor(site)})"
        return f"[`{m.group(1)}`]({_relative(site, page)})"

    def line_fn(line: str) -> str:
        # links first (their labels may hold code spans), outside code spans only; then
        # the code spans that are exactly a known path, in the text between the links
        pieces, pos = [], 0
        for m in _LINK.finditer(line):
            if line.count("`", 0, m.start()) % 2:
                continue
            pieces += [_CODE_PATH.sub(code_path, line[pos:m.start()]), link(m)]
            pos = m.end()
        pieces.append(_CODE_PATH.sub(code_path, line[pos:]))
        return "".join(pieces)

    return _outside_fences(text, line_fn), named


def figure_gallery(names: list[str], page: str, heading: str = "Figures") -> str:
    """Markdown that shows the figures ``names`` (files of figures/), one per block."""
    if not names:
        return ""
    out = [f"\n\n## {heading}\n"]
    for name in names:
        cap = _caption(name)
        url = _relative(f"figures/{name}", page)
        out.append(f'\n<figure id="{_figure_anchor(name)}" markdown="span">\n'
                   f"  ![{cap}]({url}){{ loading=lazy }}"
                   f"<figcaption>{cap} (<code>figures/{name}</code>)</figcaption>\n"
                   "</figure>\n")
    return "".join(out)


_FIG_NUMBER = re.compile(r"(?<![\w\[])([Ff]ig(?:ure)?s?\.?\s)(\d+)([a-z]?)\b")


def link_figure_numbers(text: str, gallery: list[str]) -> str:
    """Link "Fig. 2", "figs. 3-4", "Figure 8" to the figure of that number in the gallery
    of the page (figNN_*.png simulates the paper's Fig. NN), outside code and links."""
    by_number = {}
    for name in gallery:
        m = re.match(r"fig0*(\d+[a-z]?)_", name)
        if m:
            by_number.setdefault(m.group(1), name)
    if not by_number:
        return text

    def sub(m: re.Match) -> str:
        name = by_number.get(m.group(2) + m.group(3))
        if name is None:
            return m.group(0)
        return f"{m.group(1)}[{m.group(2)}{m.group(3)}](#{_figure_anchor(name)})"

    def line_fn(line: str) -> str:
        parts = re.split(r"(`[^`]*`|!?\[(?:[^\[\]]|\[[^\]]*\])*\]\([^()]*\))", line)
        return "".join(p if i % 2 else _FIG_NUMBER.sub(sub, p) for i, p in enumerate(parts))

    return _outside_fences(text, line_fn)


def _shown(text: str) -> set[str]:
    """Figures the text already shows as images."""
    return {Path(t).name for _, _, t, _ in
            (m.groups() for m in _LINK.finditer(text) if m.group(1)) if t.endswith(".png")}


def render_doc(doc: Doc, site_of: dict[str, str]) -> str:
    text = (ROOT / doc.source).read_text(encoding="utf-8")
    new, named = rewrite(text, doc.source, doc.page, site_of)
    figures_dir = ROOT / "figures"
    wanted = list(dict.fromkeys(named))
    for pattern in doc.figures:
        wanted += [p.name for p in sorted(figures_dir.glob(pattern))]
    shown = _shown(new)
    wanted = [n for n in dict.fromkeys(wanted) if n not in shown and (figures_dir / n).is_file()]
    new = link_figure_numbers(new, wanted)
    if doc.intro:
        lines = new.splitlines(keepends=True)
        at = next((i + 1 for i, ln in enumerate(lines) if ln.startswith("# ")), 0)
        lines.insert(at, f"\n!!! note \"On this site\"\n    {doc.intro}\n\n")
        new = "".join(lines)
    source_note = (f"\n\n---\n<small>Source: <code>{doc.source}</code> of the repository "
                   "(this page is built from it).</small>\n")
    return new + figure_gallery(wanted, doc.page) + source_note


# ------------------------------------------------------------------ README sections
_INCLUDE = re.compile(r"^<!--\s*include:\s*(\S+)\s*§\s*(.+?)\s*-->\s*$", re.M)


def readme_section(path: str, heading: str) -> str | None:
    """The section of a markdown file under ``heading`` (case-insensitive prefix match),
    without its heading line, up to the next heading of the same or a higher level."""
    file = ROOT / path
    if not file.is_file():
        return None
    lines = file.read_text(encoding="utf-8").splitlines(keepends=True)
    want = heading.lower()
    if want == "^intro":     # the lead text: after the title, before the first other heading
        body = []
        for line in lines[1 if lines and lines[0].startswith("# ") else 0:]:
            if re.match(r"^#+\s", line):
                break
            body.append(line)
        return "".join(body).strip("\n")
    start = level = None
    fence = False
    for i, line in enumerate(lines):
        if _FENCE.match(line):
            fence = not fence
        if fence:
            continue
        m = re.match(r"^(#+)\s+(.*)", line)
        if not m:
            continue
        if start is None and m.group(2).strip().lower().startswith(want):
            start, level = i + 1, len(m.group(1))
        elif start is not None and len(m.group(1)) <= level:
            return "".join(lines[start:i]).strip("\n")
    return "".join(lines[start:]).strip("\n") if start is not None else None


def include_sections(markdown: str, page: str, site_of: dict[str, str]) -> str:
    def sub(m: re.Match) -> str:
        path, heading = m.group(1), m.group(2)
        body = readme_section(path, heading)
        if body is None:
            log.info("%s: section %r of %s not found; left out", page, heading, path)
            return (f'!!! info "Not available"\n    The section "{heading}" of `{path}` '
                    "is not in this checkout.\n")
        return rewrite(body, path, page, site_of)[0]
    return _INCLUDE.sub(sub, markdown)


# ------------------------------------------------------------------ the C API page
_DEFINE = re.compile(r"^#define\s+(\w+)\s+(.+?)\s*(?:/\*\s*(.*?)\s*\*/)?\s*$")


def _code(lang: str, text: str) -> str:
    return f"```{lang}\n{text.rstrip()}\n```\n"


def _table(header: list[str], rows: list[list[str]]) -> str:
    esc = [[c.replace("|", "\\|") for c in r] for r in rows]
    return ("| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
            + "".join("| " + " | ".join(r) + " |\n" for r in esc))


def _header_functions(text: str) -> list[tuple[str, str, list[str]]]:
    """(name, comment, prototypes) of each documented function declaration."""
    out = []
    for m in re.finditer(r"/\*((?:(?!\*/).)*?)\*/\s*\n((?:(?:int|long|void|float|double)\s"
                         r"[^;{#]*?\([^;{]*?\)\s*;\s*\n?)+)", text, re.S):
        comment = "\n".join(ln.strip().lstrip("*").strip() for ln in m.group(1).splitlines())
        protos = [" ".join(p.split()) + ";" for p in m.group(2).split(";") if p.strip()]
        name = re.search(r"(\w+)\s*\(", protos[0]).group(1)
        out.append((name, comment.strip(), protos))
    return out


def c_api_markdown() -> str:
    """The C API reference, rendered from the generated headers (robust to their growth:
    whatever is not recognised is still in the verbatim header at the end)."""
    gen = ROOT / "generated"
    header = gen / "maglev.h"
    if not header.is_file():
        return ('!!! warning "No generated header"\n    `generated/maglev.h` is missing: '
                "run `make codegen`.\n")
    text = header.read_text(encoding="utf-8")
    defines = {}
    for line in text.splitlines():
        m = _DEFINE.match(line)
        if m:
            defines[m.group(1)] = (m.group(2), m.group(3) or "")
    out = []
    intro = re.search(r"/\*\s*(C API.*?)\*/", text, re.S)
    if intro:
        out.append("## What the header promises\n\n" + _code("text", "\n".join(
            ln.strip().lstrip("*").rstrip() for ln in intro.group(1).splitlines())))
    sizes = [[f"`{k}`", v] for k, (v, _) in defines.items()
             if re.fullmatch(r"MAGLEV_N[A-Z_]+|MAGLEV_MAX_\w+", k)]
    if sizes:
        out.append("## Vector lengths\n\n" + _table(["macro", "value"], sizes))
    status = [[f"`{k}`", v, c] for k, (v, c) in defines.items()
              if re.fullmatch(r"MAGLEV_(OK|ERR_\w+|SIM_\w+)", k)]
    if status:
        out.append("## Status codes\n\nEvery function returns one of these; on a nonzero "
                   "status nothing is written to `out`. The simulator's stop reasons use "
                   "the same table.\n\n" + _table(["code", "value", "meaning"], status))
    thresholds = [[f"`{k}`", v, c] for k, (v, c) in defines.items()
                  if re.fullmatch(r"MAGLEV_\w+_(MIN|MAX)", k) and not k.startswith("MAGLEV_MAX_")]
    if thresholds:
        out.append("## Thresholds of the singular set\n\n"
                   + _table(["macro", "value", "meaning"], thresholds))
    xm = re.search(r"((?s:/\* Every public function.*?\*/)\s*\n)?((?:#define MAGLEV_\w+ \d+\n)*"
                   r"#define MAGLEV_FOR_EACH_FUNCTION\(X\)(?:.*\\\n)*.*\n)", text)
    if xm:
        out.append("## The X-macro\n\n`MAGLEV_FOR_EACH_FUNCTION(X)` lists every public function "
                   "with its argument kinds, so that harnesses, bindings and tests can be "
                   "written once for all functions (the fuzz, sanitizer and footprint "
                   "harnesses are built this way):\n\n"
                   + _code("c", (xm.group(1) or "") + xm.group(2))
                   + "\nFor example, a table of the output lengths of all functions:\n\n"
                   + _code("c", "#define OUT_LEN(name, n_args, n_out, ...) n_out,\n"
                           "static const int out_len[MAGLEV_NFUNCTIONS] = {\n"
                           "    MAGLEV_FOR_EACH_FUNCTION(OUT_LEN)\n};"))
    rows = []
    for k in [k[len("MAGLEV_LEN_"):] for k in defines if k.startswith("MAGLEV_LEN_")]:
        if k == "none":
            continue
        length = defines.get(f"MAGLEV_LEN_{k}", ("", ""))[0]
        default = defines.get(f"MAGLEV_DEFAULT_{k}", ("", ""))[0]
        rows.append([f"`{k}`", f"`{length}`", f"`{default}`" if default else ""])
    if rows:
        out.append("## Argument kinds and default initializers\n\n`MAGLEV_LEN_<kind>` is the "
                   "length of an argument kind and `MAGLEV_DEFAULT_<kind>` a nominal "
                   "admissible value of it, usable as an initializer "
                   "(`double plant[MAGLEV_NPLANT] = MAGLEV_DEFAULT_plant;`).\n\n"
                   + _table(["kind", "length", "default initializer"], rows))
    other = [[f"`{k}`", f"`{v}`", c] for k, (v, c) in defines.items()
             if not re.match(r"MAGLEV_(N[A-Z_]+|MAX_\w+|OK|ERR_\w+|SIM_\w+|LEN_\w+|DEFAULT_\w+|"
                             r"FOR_EACH_FUNCTION|H)$", k) and not re.fullmatch(
                                 r"MAGLEV_\w+_(MIN|MAX)", k)]
    if other:
        out.append("## Other macros\n\n" + _table(["macro", "value", "comment"], other))
    funcs = _header_functions(text)
    if funcs:
        out.append("## Functions\n")
        for name, comment, protos in funcs:
            out.append(f"### `{name}`\n\n" + _code("text", comment) + "\n" + _code("c", "\n".join(protos)))
    sim = gen / "maglev_sim.h"
    if sim.is_file():
        stext = sim.read_text(encoding="utf-8")
        sfuncs = _header_functions(stext)
        sintro = re.search(r"/\*\s*(Closed-loop simulator.*?)\*/", stext, re.S)
        block = ["## The simulator (`generated/maglev_sim.h`)\n"]
        if sintro:
            block.append(_code("text", "\n".join(ln.strip().lstrip("*").rstrip()
                                                 for ln in sintro.group(1).splitlines())))
        ids = [[f"`{m.group(1)}`", m.group(2), m.group(3) or ""]
               for m in map(_DEFINE.match, stext.splitlines()) if m]
        if ids:
            block.append("\n" + _table(["macro", "value", "comment"], ids))
        for name, comment, protos in sfuncs:
            block.append(f"\n### `{name}`\n\n" + _code("text", comment) + "\n"
                         + _code("c", "\n".join(protos)))
        out.append("\n".join(block))
    others = sorted(p.name for p in gen.glob("*.h") if p.name not in ("maglev.h", "maglev_sim.h"))
    if others:
        out.append("## The other headers\n\n" + ", ".join(f"`generated/{n}`" for n in others)
                   + " are generated by the same code generator: `*_f32.h` is the same API in "
                   "true single precision (`float` literals, `sinf`, ...), and every further "
                   "plant (`ball.h`: the levitated ball) has its own prefix.\n")
    cmake = gen / "CMakeLists.txt"
    if cmake.is_file():
        out.append("## Firmware: CMake\n\n`generated/CMakeLists.txt` builds the generated C as "
                   "static libraries for a firmware project (see the "
                   "[embedded checks](embedded.md) for the cross-compiled sizes and the "
                   "processor-in-the-loop runs):\n\n"
                   + _code("cmake", cmake.read_text(encoding="utf-8"))
                   + "\nIn the firmware's own `CMakeLists.txt`:\n\n"
                   + _code("cmake", "add_subdirectory(path/to/generated maglev)\n"
                           "target_link_libraries(firmware PRIVATE maglev_f32)   # or maglev"))
    out.append("## The whole header\n\n??? abstract \"generated/maglev.h\"\n\n"
               + "".join("    " + ln + "\n" for ln in _code("c", text).splitlines()))
    return "\n\n".join(out) + "\n"


# ------------------------------------------------------------------ API reference pages
def api_index_markdown() -> str:
    rows = []
    for module, title in _api_modules():
        rows.append([f"[`{module}`]({_relative(_api_page(module), 'api/index.md')})",
                     _module_summary(module) or title])
    return ("# API reference\n\nGenerated from the numpydoc docstrings of the public modules "
            "(mkdocstrings). The stable entry point is the package itself: "
            "`maglev_sym.simulate` and the parameter types.\n\n"
            + _table(["module", "what it is"], rows))


def api_module_markdown(module: str, title: str) -> str:
    opts = ""
    if module == "maglev_sym":
        opts = "\n    options:\n      members: [" + ", ".join(
            ["simulate", "SimulationResult", "PlantParams", "NestedGains", "SlidingGains",
             "BezierReference", "SineReference"]) + "]\n      group_by_category: false\n"
    return f"::: {module}{opts}\n"


def _api_nav() -> list:
    return [{"Overview": "api/index.md"}] + [{m: _api_page(m)} for m, _ in _api_modules()]


# ------------------------------------------------------------------ mkdocs events
def _nav() -> list:
    nav = []
    for entry in NAV:
        if isinstance(entry, Section):
            items = []
            for e in entry.entries:
                if isinstance(e, Doc):
                    if _exists(e):
                        items.append({e.title: e.page})
                else:
                    items.append({e[0]: e[1]})
            if items:
                nav.append({entry.title: items})
        elif entry[1] == "api/index.md":
            nav.append({entry[0]: _api_nav()})
        else:
            nav.append({entry[0]: entry[1]})
    more = extra_docs()
    if more:
        nav.insert(len(nav) - 1, {"More": [{d.title: d.page} for d in more]})
    return nav


def on_serve(server, config, builder, **kwargs):
    """``mkdocs serve``: rebuild when a source outside docs_dir changes."""
    for name in ("README.md", "docs", "figures", "generated", "maglev_sym"):
        if (ROOT / name).exists():
            server.watch(str(ROOT / name))
    return server


def on_config(config, **kwargs):
    config["nav"] = _nav()
    return config


def on_files(files: Files, config) -> Files:
    site_of = _site_of_source()
    for doc in DOCS.values():
        if not _exists(doc):
            log.info("optional page %s: %s is missing, left out", doc.page, doc.source)
    for doc in all_docs():
        files.append(File.generated(config, doc.page, content=render_doc(doc, site_of)))
    for png in sorted((ROOT / "figures").glob("*.png")):
        files.append(File.generated(config, f"figures/{png.name}", abs_src_path=str(png)))
    files.append(File.generated(config, "api/index.md", content=api_index_markdown()))
    for module, title in _api_modules():
        files.append(File.generated(config, _api_page(module),
                                    content=api_module_markdown(module, title)))
    return files


def on_page_markdown(markdown: str, page, config, files, **kwargs) -> str:
    site_of = _site_of_source()
    markdown = include_sections(markdown, page.file.src_uri, site_of)
    # a link of the site's own pages to an optional page that is not built (document or
    # module missing, MAGLEV_DOCS_NO_API) keeps its words; an API page -> the API overview
    here = page.file.src_uri

    def own_link(m: re.Match) -> str:
        target = posixpath.normpath(posixpath.join(posixpath.dirname(here), m.group(2)))
        if files.get_file_from_path(target) is not None:
            return m.group(0)
        if target.startswith("api/") and target != "api/index.md":
            return f"[{m.group(1)}]({_relative('api/index.md', here)})"
        log.info("%s: link to %s left out (no such page)", here, target)
        return m.group(1)

    if files.get_file_from_path(here) is not None and not page.file.generated_by:
        markdown = _outside_fences(markdown, lambda line: re.sub(
            r"(?<!!)\[([^\]]*)\]\(((?!\w+:)[^()\s#]+\.md)(?:#[\w.-]*)?\)", own_link, line))
    if "<!-- maglev:c-api -->" in markdown:
        markdown = markdown.replace("<!-- maglev:c-api -->", c_api_markdown())
    return markdown
