"""The repository's documents as pages of the documentation site (used by hooks.py).

Links and figure paths written for the repository (``figures/x.png``, ``../figures/x.png``,
``docs/ERRATA.md``, ``../shared/...``) are rewritten for the site, the figures a page
talks about are shown (``<img>``), not only named, and sections of a markdown file are
included into the site's own pages (``<!-- include: README.md § Heading -->``).
"""

from __future__ import annotations

import logging
import posixpath
import re
from dataclasses import dataclass
from pathlib import Path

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
    append: str = ""          # markdown of the site's own after the document (a marker)


def relative(target: str, page: str) -> str:
    """The relative URL of site file ``target`` seen from the page ``page``."""
    return posixpath.relpath(target, posixpath.dirname(page) or ".")


_FENCE = re.compile(r"^\s*(```|~~~)")


def outside_fences(text: str, fn) -> str:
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
            url = relative(site_of[path], page) + ("#" + anchor if anchor else "")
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
        return f"[`{m.group(1)}`]({relative(site, page)})"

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

    return outside_fences(text, line_fn), named


def figure_gallery(names: list[str], page: str, heading: str = "Figures") -> str:
    """Markdown that shows the figures ``names`` (files of figures/), one per block."""
    if not names:
        return ""
    out = [f"\n\n## {heading}\n"]
    for name in names:
        cap = _caption(name)
        url = relative(f"figures/{name}", page)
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

    return outside_fences(text, line_fn)


def shown_figures(text: str) -> set[str]:
    """Figures (file names) the markdown ``text`` already shows as images."""
    return {Path(t).name for _, _, t, _ in
            (m.groups() for m in _LINK.finditer(text) if m.group(1)) if t.endswith(".png")}


def render_doc(doc: Doc, site_of: dict[str, str]) -> str:
    text = (ROOT / doc.source).read_text(encoding="utf-8")
    new, named = rewrite(text, doc.source, doc.page, site_of)
    figures_dir = ROOT / "figures"
    wanted = list(dict.fromkeys(named))
    for pattern in doc.figures:
        wanted += [p.name for p in sorted(figures_dir.glob(pattern))]
    shown = shown_figures(new)
    wanted = [n for n in dict.fromkeys(wanted) if n not in shown and (figures_dir / n).is_file()]
    new = link_figure_numbers(new, wanted)
    if doc.intro:
        lines = new.splitlines(keepends=True)
        at = next((i + 1 for i, ln in enumerate(lines) if ln.startswith("# ")), 0)
        lines.insert(at, f"\n!!! note \"On this site\"\n    {doc.intro}\n\n")
        new = "".join(lines)
    source_note = (f"\n\n---\n<small>Source: <code>{doc.source}</code> of the repository "
                   "(this page is built from it).</small>\n")
    append = f"\n\n{doc.append}\n" if doc.append else ""
    return new + figure_gallery(wanted, doc.page) + append + source_note


# ------------------------------------------------------------------ sections of a file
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



def code(lang: str, text: str) -> str:
    return f"```{lang}\n{text.rstrip()}\n```\n"


def table(header: list[str], rows: list[list[str]]) -> str:
    esc = [[c.replace("|", "\\|") for c in r] for r in rows]
    return ("| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
            + "".join("| " + " | ".join(r) + " |\n" for r in esc))


