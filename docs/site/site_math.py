"""The site's mathematics, typeset at build time: TeX -> MathML (latex2mathml).

``pymdownx.arithmatex`` (generic mode) keeps the TeX of ``\\( ... \\)`` and ``\\[ ... \\]``
out of the Markdown parser and wraps it as ``<span class="arithmatex">\\(...\\)</span>``
(inline) or ``<div class="arithmatex">\\[...\\]</div>`` (display).  Here each of them is
replaced by MathML, which browsers render natively: no MathJax, no script, no network.
A formula that cannot be converted, or whose MathML still holds a TeX command (a macro
latex2mathml does not know), is logged as a warning, so the strict build fails on it
instead of showing raw TeX.
"""

from __future__ import annotations

import html
import logging
import re

from latex2mathml.converter import convert

log = logging.getLogger("mkdocs.hooks.maglev_sym")

_MATH = re.compile(r'<(span|div) class="arithmatex">(.*?)</\1>', re.S)
_DELIMITERS = {"\\(": ("\\)", False), "\\[": ("\\]", True), "$$": ("$$", True), "$": ("$", False)}
#: what no correct MathML from latex2mathml holds: a TeX command left as text, or a bare
#: ampersand (alignment it does not implement)
_LEFT_OVER = re.compile(r">[^<]*(\\[A-Za-z]+|&(?![#\w]+;))[^<]*<")


_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|\s+|.", re.S)
_FUNCTIONS = {"\\" + f for f in ("sin cos tan cot sec csc sinh cosh tanh arcsin arccos "
                                   "arctan exp log ln det max min").split()}
_GREEK = re.compile(r"\\(?:var)?(?:alpha|beta|gamma|delta|epsilon|zeta|eta|theta|iota|kappa|"
                    r"lambda|mu|nu|xi|pi|rho|sigma|tau|upsilon|phi|chi|psi|omega|"
                    r"Gamma|Delta|Theta|Lambda|Xi|Pi|Sigma|Upsilon|Phi|Psi|Omega)")


def _is_ord(token: str) -> bool:
    """Does ``token`` end an ordinary atom (a variable, a number, a group, a Greek letter)?"""
    return bool(re.fullmatch(r"[A-Za-z0-9}\)\]]", token) or _GREEK.fullmatch(token))


def space_functions(tex: str) -> str:
    """TeX's thin spaces around ``\\sin``, ``\\cos``, ...: between an ordinary atom and the
    function, and between the function (with its scripts) and its argument when the
    argument is not in parentheses.  latex2mathml writes ``<mi>sin</mi>`` with no space
    (``l\\sin x_1`` would show as "lsinx")."""
    tokens = _TOKEN.findall(tex)
    out, i = [], 0
    while i < len(tokens):
        tok = tokens[i]
        if tok not in _FUNCTIONS:
            out.append(tok)
            i += 1
            continue
        before = next((t for t in reversed(out) if not t.isspace()), "")
        if _is_ord(before):
            out.append("\\,")
        out.append(tok)
        i += 1
        while i < len(tokens) and tokens[i] in ("^", "_"):      # \sin^2, \log_{10}
            out.append(tokens[i])
            i += 1
            depth = 0
            while i < len(tokens):
                out.append(tokens[i])
                depth += {"{": 1, "}": -1}.get(tokens[i], 0)
                i += 1
                if depth == 0 and not out[-1].isspace():
                    break
        after = next((t for t in tokens[i:] if not t.isspace()), "")
        if after and (after[0].isalnum() or (after.startswith("\\") and after[1:2].isalpha()
                                             and after not in ("\\left", "\\right", "\\,"))):
            out.append("\\,")
    return "".join(out)


def split_delimiters(body: str) -> tuple[str, bool] | None:
    """The TeX inside arithmatex's delimiters, and whether it is display math."""
    for start, (end, display) in _DELIMITERS.items():
        if body.startswith(start) and body.endswith(end) and len(body) >= len(start) + len(end):
            return body[len(start):len(body) - len(end)], display
    if body.startswith("\\begin{"):
        return body, True
    return None


def tex_to_mathml(tex: str, display: bool) -> str:
    """MathML of the TeX ``tex``.

    Raises
    ------
    ValueError
        If latex2mathml cannot convert it, or leaves TeX in its output.
    """
    try:
        mathml = convert(space_functions(tex), display="block" if display else "inline")
    except Exception as exc:     # latex2mathml raises its own exception types
        raise ValueError(f"latex2mathml cannot convert it ({type(exc).__name__}: {exc})") from exc
    left = _LEFT_OVER.search(mathml)
    if left:
        raise ValueError(f"its MathML still holds {left.group(1)!r} (not supported)")
    return mathml


def render_math(page_html: str, where: str) -> str:
    """``page_html`` with every arithmatex formula replaced by MathML."""
    def sub(m: re.Match) -> str:
        body = html.unescape(m.group(2)).strip()
        found = split_delimiters(body)
        if found is None:
            log.warning("%s: formula without delimiters left as TeX: %r", where, body)
            return m.group(0)
        try:
            mathml = tex_to_mathml(*found)
        except ValueError as exc:
            log.warning("%s: formula %r left as TeX: %s", where, body, exc)
            return m.group(0)
        return f'<{m.group(1)} class="arithmatex">{mathml}</{m.group(1)}>'
    return _MATH.sub(sub, page_html)
