"""The API reference of the documentation site: one page per public module that exists,
rendered by mkdocstrings from the numpydoc docstrings (``MAGLEV_DOCS_NO_API=1``: none, for
a quick preview).
"""

from __future__ import annotations

import ast
import logging
import os
import re
from pathlib import Path

from site_pages import ROOT, relative, table

log = logging.getLogger("mkdocs.hooks.maglev_sym")

#: the public modules of the API reference: (module, title); a missing one is an error
#: of the strict build (a module that moved must be renamed here)
API_MODULES = [
    ("maglev_sym", "maglev_sym: simulate and the parameter types"),
    ("maglev_sym.runtime.simulation", "simulation"),
    ("maglev_sym.spec.vectors", "spec.vectors: parameter vectors"),
    ("maglev_sym.spec.status", "spec.status: status codes"),
    ("maglev_sym.plants", "plants"),
    ("maglev_sym.controllers", "controllers"),
    ("maglev_sym.references", "references"),
    ("maglev_sym.symbolic.flatness", "symbolic.flatness: the derivation"),
    ("maglev_sym.paper.names", "paper.names: the beam balance under the paper's names"),
    ("maglev_sym.symbolic.equilibrium", "symbolic.equilibrium: equilibria"),
    ("maglev_sym.studies.readings", "studies.readings: the readings of Section 4"),
    ("maglev_sym.codegen", "codegen"),
    ("maglev_sym.runtime.build", "build"),
    ("maglev_sym.runtime.bindings", "bindings"),
    ("maglev_sym.sweeps", "sweeps"),
    ("maglev_sym.runtime.interop", "interop"),
]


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


def api_modules() -> list[tuple[str, str]]:
    if os.environ.get("MAGLEV_DOCS_NO_API"):      # a quick preview without mkdocstrings
        return []
    out = []
    for name, title in API_MODULES:
        if _module_file(name) is None:
            log.warning("API reference: module %s does not exist (moved? rename it in "
                        "docs/site/site_api.py API_MODULES)", name)
            continue
        out.append((name, title))
    return out


def api_page(module: str) -> str:
    return "api/" + module.replace(".", "-") + ".md"


# ------------------------------------------------------------------ API reference pages
def api_index_markdown() -> str:
    rows = []
    for module, title in api_modules():
        rows.append([f"[`{module}`]({relative(api_page(module), 'api/index.md')})",
                     _module_summary(module) or title])
    return ("# API reference\n\nGenerated from the numpydoc docstrings of the public modules "
            "(mkdocstrings). The stable entry point is the package itself: "
            "`maglev_sym.simulate` and the parameter types.\n\n"
            + table(["module", "what it is"], rows))


def api_module_markdown(module: str, title: str) -> str:
    opts = ""
    if module == "maglev_sym":
        opts = "\n    options:\n      members: [" + ", ".join(
            ["simulate", "equilibrium_state", "SimulationResult", "PlantParams",
             "NestedGains", "SlidingGains", "BezierReference", "SineReference"]
        ) + "]\n      group_by_category: false\n"
    return f"::: {module}{opts}\n"


def api_nav() -> list:
    return [{"Overview": "api/index.md"}] + [{m: api_page(m)} for m, _ in api_modules()]

