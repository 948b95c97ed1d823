"""MkDocs hook of the maglev_sym documentation site (``mkdocs build --strict``).

The site reuses the repository's own texts instead of copies of them:

* ``docs/*.md`` (errata, reproduction report, embedded checks, sweeps, benchmarks, ...)
  become pages, their links and figures rewritten for the site (``site_pages.py``);
* ``figures/*.png`` are added as site files; the home page shows some of them
  (``<!-- maglev:figures a.png b.png -->``);
* sections of ``README.md`` and of ``docs/*.md`` are included into the site's own pages
  (``<!-- include: README.md § Heading -->``);
* the C API page is ``docs/C_API.md`` followed by a reference rendered from
  ``generated/maglev.h``, ``generated/maglev_sim.h`` and ``generated/CMakeLists.txt``
  (``<!-- maglev:c-api -->``, ``site_c_api.py``);
* the API reference (mkdocstrings, numpydoc docstrings) has one page per public module
  that exists (``site_api.py``; ``MAGLEV_DOCS_NO_API=1``: none, for a quick preview);
* the mathematics is typeset at build time, TeX -> MathML (``site_math.py``): the site
  loads nothing from the network (no MathJax, no web fonts).

Every source is optional: a missing document, figure, module or README section drops
out of the site (and the navigation, which is built here) instead of breaking the
strict build.  Nothing is written into the repository: all pages are virtual files.
"""

from __future__ import annotations

import logging
import posixpath
import re
from dataclasses import dataclass, field

from mkdocs.structure.files import File, Files
from site_api import api_index_markdown, api_module_markdown, api_modules, api_nav, api_page
from site_c_api import c_api_markdown
from site_math import render_math
from site_pages import (
    ROOT,
    Doc,
    figure_gallery,
    include_sections,
    outside_fences,
    relative,
    render_doc,
    shown_figures,
)

log = logging.getLogger("mkdocs.hooks.maglev_sym")


@dataclass
class Section:
    title: str
    entries: list = field(default_factory=list)   # (title, page) or (title, Doc)


# ------------------------------------------------------------------ the site's content
_C_API_MARKER = "<!-- maglev:c-api -->"

#: the documents of docs/ (a missing one is skipped)
DOCS = {
    "findings": Doc("What we found", "docs/FINDINGS.md", "findings.md"),
    "errata": Doc("Errata", "docs/ERRATA.md", "errata.md",
                  ("fig02_rest_to_rest_tracking.png", "fig05_sine_tracking.png",
                   "fig08_initial_angles.png", "fig08b_initial_angles_equilibrium_current.png"),
                  "The simulations of the experiments the errata discuss are shown at the end "
                  "of this page; every figure is on the [Reproduction](reproduction.md) page."),
    "paper-check": Doc("Paper check", "docs/paper-check.md", "paper-check.md"),
    "reproduction": Doc("Reproduction", "docs/REPRODUCTION.md", "reproduction.md",
                        ("fig[0-9]*.png",)),
    "scaled": Doc("Scaled controller", "docs/SCALED_CONTROLLER.md", "scaled-controller.md"),
    "nested-integral": Doc("Nested saturation with integral action",
                           "docs/NESTED_INTEGRAL.md", "nested-integral.md"),
    "super-twisting": Doc("Super-twisting sliding mode", "docs/SUPER_TWISTING.md",
                          "super-twisting.md"),
    "controllers": Doc("Controllers compared", "docs/CONTROLLERS.md", "controllers.md",
                       ("compare_*.png",)),
    "margins": Doc("Margins of the linearised loops", "docs/MARGINS.md", "margins.md"),
    "ball": Doc("Levitated ball", "docs/LEVITATED_BALL.md", "levitated-ball.md",
                ("ball_*.png",)),
    "install": Doc("Installing", "docs/INSTALL.md", "install.md"),
    "python-api": Doc("Python API", "docs/PYTHON_API.md", "python-api.md"),
    "cli": Doc("Command line", "docs/CLI.md", "cli.md"),
    "make-targets": Doc("Make targets", "docs/MAKE_TARGETS.md", "make-targets.md"),
    "c-api": Doc("The C API", "docs/C_API.md", "c-api.md",
                 append="## Reference, from the generated headers\n\n" + _C_API_MARKER),
    "c-contract": Doc("The C contract", "docs/C_CONTRACT.md", "c-contract.md"),
    "firmware": Doc("Firmware packaging", "docs/FIRMWARE.md", "firmware.md"),
    "embedded": Doc("Embedded checks", "docs/EMBEDDED.md", "embedded.md"),
    "misra": Doc("MISRA C:2012 compliance matrix", "docs/MISRA.md", "misra.md"),
    "interop": Doc("Interoperability", "docs/INTEROP.md", "interop.md"),
    "sweeps": Doc("Sweeps", "docs/SWEEPS.md", "sweeps.md", ("sweep_*.png",)),
    "benchmarks": Doc("Benchmarks", "docs/BENCHMARKS.md", "benchmarks.md"),
    "mutation": Doc("Mutation testing", "docs/MUTATION.md", "mutation.md"),
    "pipeline": Doc("The pipeline", "docs/PIPELINE.md", "pipeline.md"),
    "architecture": Doc("Architecture", "docs/ARCHITECTURE.md", "architecture.md"),
    "extending": Doc("Extending", "docs/EXTENDING.md", "extending.md"),
}

#: the navigation; a Doc entry whose source is missing is left out
NAV = [
    ("Home", "index.md"),
    ("Getting started", "getting-started.md"),
    Section("Using it", [DOCS[k] for k in ("install", "python-api", "cli", "make-targets",
                                           "c-api", "c-contract", "firmware", "embedded",
                                           "misra", "interop")]),
    Section("The controller", [("The derivation", "derivation.md")]
            + [DOCS[k] for k in ("findings", "paper-check", "errata", "scaled",
                                 "nested-integral", "super-twisting")]),
    Section("Results", [DOCS[k] for k in ("reproduction", "controllers", "margins", "sweeps",
                                          "benchmarks", "ball", "mutation")]),
    Section("Inside", [DOCS[k] for k in ("pipeline", "architecture", "extending")]),
    ("API reference", "api/index.md"),     # its module pages are added by api_nav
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
    for md in sorted((ROOT / "docs" / "site" / "pages").glob("*.md")):   # the site's own
        out[f"docs/site/pages/{md.name}"] = md.name
    for png in sorted((ROOT / "figures").glob("*.png")):
        out[f"figures/{png.name}"] = f"figures/{png.name}"
    return out


_FIGURES = re.compile(r"^<!--\s*maglev:figures\s+(.+?)\s*-->\s*$", re.M)


def show_figures(markdown: str, page: str) -> str:
    """Expand ``<!-- maglev:figures a.png b.png -->``: the figures of figures/ that exist
    and that the page does not show already (a missing one is left out)."""
    def sub(m: re.Match) -> str:
        shown = shown_figures(markdown)
        names = [n for n in m.group(1).split()
                 if (ROOT / "figures" / n).is_file() and n not in shown]
        for n in sorted(set(m.group(1).split()) - set(names) - shown):
            log.info("%s: figure %s is missing, left out", page, n)
        return figure_gallery(names, page, heading="Figures").lstrip("\n")
    return _FIGURES.sub(sub, markdown)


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
            nav.append({entry[0]: api_nav()})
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
    for module, title in api_modules():
        files.append(File.generated(config, api_page(module),
                                    content=api_module_markdown(module, title)))
    return files


def _drop_dead_own_links(markdown: str, here: str, files: Files) -> str:
    """A link of the site's own pages to an optional page that is not built (document or
    module missing, MAGLEV_DOCS_NO_API) keeps its words; an API page -> the API overview."""
    def own_link(m: re.Match) -> str:
        target = posixpath.normpath(posixpath.join(posixpath.dirname(here), m.group(2)))
        if files.get_file_from_path(target) is not None:
            return m.group(0)
        if target.startswith("api/") and target != "api/index.md":
            return f"[{m.group(1)}]({relative('api/index.md', here)})"
        log.info("%s: link to %s left out (no such page)", here, target)
        return m.group(1)

    return outside_fences(markdown, lambda line: re.sub(
        r"(?<!!)\[([^\]]*)\]\(((?!\w+:)[^()\s#]+\.md)(?:#[\w.-]*)?\)", own_link, line))


def on_page_markdown(markdown: str, page, config, files, **kwargs) -> str:
    here = page.file.src_uri
    markdown = include_sections(markdown, here, _site_of_source())
    if files.get_file_from_path(here) is not None and not page.file.generated_by:
        markdown = _drop_dead_own_links(markdown, here, files)
    markdown = show_figures(markdown, here)
    if _C_API_MARKER in markdown:
        markdown = markdown.replace(_C_API_MARKER, c_api_markdown())
    return markdown


def on_page_content(html: str, page, config, files, **kwargs) -> str:
    """TeX -> MathML, at build time (no MathJax: the page works offline)."""
    return render_math(html, page.file.src_uri)
