"""The documentation site (mkdocs.yml, docs/site/): builds with warnings as errors, every
page is there, the figures are shown (the home page too), the API reference comes from
the docstrings, no page needs the network (every script, stylesheet, font and image is a
file of the site; the mathematics is MathML typeset at build time, not TeX for a script).

Skipped when MkDocs is not installed (``pip install -e '.[docs]'``)."""

from __future__ import annotations

import html
import inspect
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

for _mod in ("mkdocs", "mkdocstrings", "mkdocstrings_handlers.python", "material", "latex2mathml"):
    pytest.importorskip(_mod, reason=f"the docs site needs {_mod} (pip install -e '.[docs]')")

ROOT = Path(__file__).resolve().parents[1]

#: pages that must always be on the site (site path of the page's index.html)
PAGES = ["", "getting-started", "derivation", "c-api", "errata", "paper-check", "reproduction",
         "extending", "embedded", "sweeps", "benchmarks", "api", "api/maglev_sym", "findings",
         "install", "python-api", "cli", "make-targets", "pipeline"]


def _build(root: Path, site: Path, **env) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=root, capture_output=True, text=True, timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1", **env})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "WARNING" not in proc.stderr, proc.stderr
    return proc


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs") / "site"
    _build(ROOT, out)
    return out


def _page(site: Path, name: str) -> str:
    return (site / name / "index.html").read_text(encoding="utf-8")


def _article(page: str) -> str:
    """The page's content (the article element), without the theme's navigation."""
    start, end = page.find("<article"), page.rfind("</article>")
    assert start >= 0 and end > start, "no <article> in the page"
    return page[start:end]


def _text(fragment: str, sep: str = " ") -> str:
    """The text of an HTML fragment (``sep=""``: keeps highlighted code in one piece)."""
    return " ".join(html.unescape(re.sub(r"<[^>]+>", sep, fragment)).split())


def _imgs(fragment: str) -> list[str]:
    return re.findall(r"<img\b[^>]*\bsrc=\"([^\"]+)\"", fragment)


def test_every_page_exists(site):
    for name in PAGES:
        assert (site / name / "index.html").is_file(), f"missing page /{name}/"
    # every document of docs/ is on the site (built from it, not copied)
    sources = set()
    for page in site.rglob("index.html"):
        sources |= set(re.findall(r"Source: <code>(docs/[^<]+\.md)</code>",
                                  page.read_text(encoding="utf-8")))
    assert {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")} <= sources


def test_reproduction_shows_its_figures(site):
    art = _article(_page(site, "reproduction"))
    page_dir = site / "reproduction"
    shown = {}
    for src in _imgs(art):
        path = (page_dir / unquote(urlparse(src).path)).resolve()
        assert path.is_file(), f"<img src={src!r}> points to no file"
        shown[path.name] = path
    report = (ROOT / "docs" / "REPRODUCTION.md").read_text(encoding="utf-8")
    wanted = {p.name for p in (ROOT / "figures").glob("fig[0-9]*.png")}
    wanted |= {Path(m).name for m in re.findall(r"figures/([\w.-]+\.png)", report)}
    assert wanted, "no figures in figures/ (make demo)"
    assert wanted <= set(shown), f"not shown: {sorted(wanted - set(shown))}"
    for name in wanted:
        assert shown[name].read_bytes() == (ROOT / "figures" / name).read_bytes()
    # the report's own text is there, and no repository path is left as a dead link
    first = next(ln for ln in report.splitlines() if ln.startswith("# "))[2:]
    assert first in _text(art)


def test_errata_and_sweeps_show_figures(site):
    for name in ("errata", "sweeps"):
        art = _article(_page(site, name))
        assert _imgs(art), f"/{name}/ shows no figure"
        for src in _imgs(art):
            assert (site / name / unquote(urlparse(src).path)).resolve().is_file(), src


def test_api_reference_has_the_docstring_of_simulate(site):
    import maglev_sym

    text = _text(_article(_page(site, "api/maglev_sym")))
    doc = inspect.getdoc(maglev_sym.simulate)
    summary = doc.splitlines()[0]
    assert summary in text
    for name in inspect.signature(maglev_sym.simulate).parameters:
        assert name in text, f"parameter {name} of simulate not documented"
    # a parameter description, word for word (numpydoc "x0 : sequence of float")
    m = re.search(r"^x0 : .*\n\s+(.+)$", doc, re.M)
    assert m and " ".join(m.group(1).split()) in text
    for cls in ("SimulationResult", "PlantParams", "NestedGains", "SlidingGains",
                "BezierReference", "SineReference"):
        assert cls in text
    # the dataclasses built at import time carry their field documentation
    assert "Coil resistance" in text


def test_getting_started_and_c_api(site):
    text = _text(_article(_page(site, "getting-started")), sep="")
    for needle in ("make demo", "make test", "ms.simulate(", "python -m maglev_sym"):
        assert needle in text, needle
    header = (ROOT / "generated" / "maglev.h").read_text(encoding="utf-8")
    c_api = _text(_article(_page(site, "c-api")))
    for fn in re.findall(r"^\s*X\((\w+),", header, re.M):
        assert f"maglev_{fn}" in c_api, fn
    for code in re.findall(r"^#define (MAGLEV_(?:OK|ERR_\w+))\s", header, re.M):
        assert code in c_api, code
    assert "MAGLEV_FOR_EACH_FUNCTION" in c_api and "MAGLEV_DEFAULT_plant" in c_api
    assert "maglev_simulate" in c_api and "add_library" in c_api


def test_no_dead_relative_links(site):
    for page in site.rglob("*.html"):
        art = page.read_text(encoding="utf-8")
        if "<article" in art:
            art = _article(art)
        for url in re.findall(r"(?:href|src)=\"([^\"#]+)(?:#[^\"]*)?\"", art):
            if re.match(r"^[a-z][a-z0-9+.-]*:|^//", url):
                continue
            target = (page.parent / unquote(url)).resolve()
            if target.is_dir():
                target = target / "index.html"
            assert target.is_file(), f"{page.relative_to(site)}: dead link {url}"
        assert "shared/paper" not in re.sub(r"<code>[^<]*</code>", "", art), page


def test_missing_and_new_documents_do_not_break_the_build(tmp_path):
    """A copy of the sources without some optional documents, with a new one, and without
    the API reference (quick): still builds strictly; the new one is on the site."""
    root = tmp_path / "repo"
    root.mkdir()
    for name in ("mkdocs.yml", "README.md"):
        shutil.copy2(ROOT / name, root / name)
    for name in ("docs", "figures", "generated"):
        shutil.copytree(ROOT / name, root / name, ignore=shutil.ignore_patterns("*.c"))
    for name in ("BENCHMARKS.md", "SWEEPS.md", "INTEROP.md"):
        (root / "docs" / name).unlink(missing_ok=True)
    (root / "docs" / "NEW_THING.md").write_text(
        "# A new thing: added later\n\nSee [the errata](ERRATA.md), `docs/REPRODUCTION.md`, "
        "[the code](../maglev_sym/cli.py) and ![a figure](../figures/fig02_rest_to_rest_tracking.png).\n",
        encoding="utf-8")
    _build(root, tmp_path / "site", MAGLEV_DOCS_NO_API="1")
    new = _page(tmp_path / "site", "more/new-thing")
    assert "A new thing" in new and 'href="../../errata/"' in new
    assert not (tmp_path / "site" / "benchmarks").exists()


# ------------------------------------------------------------------ works offline
#: the attributes by which an element makes the browser fetch something
_FETCHING = {"script": ("src",), "link": ("href",), "img": ("src", "srcset"),
             "source": ("src", "srcset"), "iframe": ("src",), "embed": ("src",),
             "object": ("data",), "video": ("src", "poster"), "audio": ("src",),
             "track": ("src",), "image": ("href", "xlink:href"), "use": ("href", "xlink:href"),
             "input": ("src",)}
_CSS_URL = re.compile(r"""url\(\s*(['"]?)([^'")]+)\1\s*\)|@import\s+(['"])([^'"]+)\3""")


class _Fetches(HTMLParser):
    """The URLs an HTML page makes the browser fetch: resource attributes, and the url()s
    and @imports of its style attributes and <style> elements."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.urls: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if value is None:
                continue
            if name in _FETCHING.get(tag, ()):
                self.urls += ([u.strip().split()[0] for u in value.split(",") if u.strip()]
                              if name == "srcset" else [value.strip()])
            if name == "style":
                self.urls += css_urls(value)
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.urls += css_urls(data)


def css_urls(css: str) -> list[str]:
    return [m.group(2) or m.group(4) for m in _CSS_URL.finditer(css)]


def _remote(url: str) -> bool:
    """A URL that is not a file of the site (``data:`` is inline, so local)."""
    return bool(re.match(r"^(?:[a-z][a-z0-9+.-]*:|//)", url, re.I)) and not url.startswith("data:")


def _local_file(site: Path, base: Path, url: str) -> Path:
    """The file of the site a local URL names (``/x``: from the site's root, as a server
    serves 404.html; a folder: its index.html)."""
    path = unquote(urlparse(url).path)
    target = (site / path.lstrip("/") if path.startswith("/") else base / path).resolve()
    return target / "index.html" if target.is_dir() else target


def page_fetches(page: str) -> list[str]:
    parser = _Fetches()
    parser.feed(page)
    return parser.urls


def test_the_fetch_scanner_sees_what_a_browser_fetches():
    """The scanner of the offline test, on the things it must catch (and what it must not)."""
    page = ('<script src="https://cdn.example/mathjax.js"></script>'
            '<link rel="stylesheet" href="//fonts.example/css">'
            '<img srcset="a.png 1x, http://x.example/b.png 2x">'
            '<div style="background: url(\'https://x.example/c.png\')"></div>'
            '<style>@import "https://x.example/d.css";</style>'
            '<a href="https://example.org/">a link is not fetched</a>'
            '<img src="data:image/png;base64,AAAA"><img src="../figures/e.png">')
    remote = [u for u in page_fetches(page) if _remote(u)]
    assert remote == ["https://cdn.example/mathjax.js", "//fonts.example/css",
                      "http://x.example/b.png", "https://x.example/c.png",
                      "https://x.example/d.css"]


def test_no_page_needs_the_network(site):
    """Every script, stylesheet, font, image and frame of every built page, and every url()
    of the site's stylesheets, is a file of the site: the site works offline (today's
    failure: MathJax from a CDN, the derivation showing raw TeX)."""
    remote, missing = [], []
    for page in sorted(site.rglob("*.html")):
        for url in page_fetches(page.read_text(encoding="utf-8")):
            if _remote(url):
                remote.append(f"{page.relative_to(site)}: {url}")
            elif not url.startswith("data:"):
                if not _local_file(site, page.parent, url).is_file():
                    missing.append(f"{page.relative_to(site)}: {url}")
    for css in sorted(site.rglob("*.css")):
        for url in css_urls(css.read_text(encoding="utf-8")):
            if _remote(url):
                remote.append(f"{css.relative_to(site)}: {url}")
            elif not url.startswith(("data:", "#")):
                if not _local_file(site, css.parent, url).is_file():
                    missing.append(f"{css.relative_to(site)}: {url}")
    assert not remote, "fetched from the network:\n" + "\n".join(remote[:20])
    assert not missing, "fetched, but not in the site:\n" + "\n".join(missing[:20])
    assert any(site.rglob("*.css")), "no stylesheet built: nothing was checked"


def test_the_derivation_shows_typeset_math_not_tex(site):
    """Every formula of the derivation page is MathML in the built page; no TeX is left for
    a script to typeset."""
    source = (ROOT / "docs" / "site" / "pages" / "derivation.md").read_text(encoding="utf-8")
    formulas = len(re.findall(r"\\\(", source)) + len(re.findall(r"\\\[", source))
    assert formulas >= 10, "the derivation page has no formulas to check"
    art = _article(_page(site, "derivation"))
    assert len(re.findall(r"<math\b", art)) == formulas
    assert "<mfrac>" in art and "<msub>" in art and "<msqrt>" in art
    prose = re.sub(r"<(pre|code)\b.*?</\1>", "", art, flags=re.S)
    for tex in ("\\(", "\\)", "\\[", "\\]", "$$", "\\frac", "\\alpha", "\\sin"):
        assert tex not in html.unescape(prose), f"raw TeX {tex!r} left in the derivation page"
    assert "mathjax" not in _page(site, "derivation").lower()


def test_the_home_page_shows_figures(site):
    """The home page shows the README's figure and more, as files of the site equal to
    figures/."""
    art = _article(_page(site, ""))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    first = re.search(r"!\[[^\]]*\]\((figures/[\w.-]+\.png)\)", readme)
    assert first, "the README shows no figure"
    shown = {}
    for src in _imgs(art):
        path = (site / unquote(urlparse(src).path)).resolve()
        assert path.is_file(), f"<img src={src!r}> points to no file"
        shown[path.name] = path
    assert Path(first.group(1)).name in shown
    assert len(shown) >= 3, sorted(shown)
    for name, path in shown.items():
        assert path.read_bytes() == (ROOT / "figures" / name).read_bytes()
