"""docs/ARCHITECTURE.md and docs/architecture.svg, generated from the package's import graph.

    .venv/bin/python docs/site/architecture.py          # make architecture: (re)write both
    .venv/bin/python docs/site/architecture.py --check  # exit 1 if either is stale

The layers and their order are declared once, here (:data:`LAYERS`); everything else --
the modules of each layer, which layers each imports, the one-line role of each package
(its docstring) -- is read from the source, so the map cannot go stale:
tests/test_layout.py enforces the order (no import goes up, no cycle) and that the
committed files equal what this script writes.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "maglev_sym"

#: the layers, lowest first: a module may import its own layer and the layers below it
LAYERS = ("files", "spec", "plants", "references", "symbolic", "controllers", "paper",
          "codegen", "runtime", "sweeps", "analysis", "studies", "reports", "embedded", "cli")
#: the stages a newcomer meets, in order, and the layers of each
STAGES = (
    ("what a user declares", ("spec", "plants", "references", "controllers")),
    ("what is derived", ("symbolic", "paper")),
    ("what is generated", ("codegen",)),
    ("what runs", ("runtime", "sweeps")),
    ("what is studied and reported", ("analysis", "studies", "reports")),
    ("the tools around it", ("embedded", "cli")),
    ("shared by all", ("files",)),
)
#: where a change of a given kind goes (each path is checked to exist by the tests)
CHANGES = (
    ("add a controller", "maglev_sym/controllers/", "one module defining `CONTROLLER` "
     "(docs/EXTENDING.md); nothing else is edited: codegen, the simulator, `simulate`, the "
     "CLI, the sweeps and the tests iterate the registry"),
    ("add a plant", "maglev_sym/plants/", "one module defining `PLANT`; a plant that differs "
     "only in its numbers is a parameter set of an existing plant, not a new plant"),
    ("add a reference", "maglev_sym/references/__init__.py", "a `Reference` with its "
     "parameter `Vector` and its derivatives"),
    ("a new runtime vector, a constraint, a status code", "maglev_sym/spec/",
     "`Vector`/`Field`/`Constraint` (vectors.py), the status table (status.py)"),
    ("the derivation (flatness, h, p, singular set)", "maglev_sym/symbolic/flatness.py", ""),
    ("a printed equation of the paper", "maglev_sym/paper/printed.py", "transcribed as "
     "printed; the check against the derivation is paper/check.py"),
    ("the list of generated functions, their checks", "maglev_sym/codegen/functions.py",
     "argument kinds: codegen/kinds.py, runtime limits: codegen/limits.py"),
    ("how C is printed", "maglev_sym/codegen/c_printer.py", "header, source, manifest: "
     "codegen/header.py, source.py, manifest.py"),
    ("the generated simulator", "maglev_sym/codegen/", "the simulator's generator and its "
     "C templates"),
    ("finding, building or loading the library", "maglev_sym/runtime/build.py",
     "resources.py finds the sources; bindings.py declares and calls the C functions (with "
     "c_memory.py, the only ctypes users); limits.py, ticks.py: the checked extra entry points"),
    ("`simulate()` and its argument checks", "maglev_sym/runtime/simulation.py",
     "the Python twin: runtime/twin.py"),
    ("a batch of runs (grids, random samples, Dask)", "maglev_sym/sweeps/", ""),
    ("the definition of a run that tracks", "maglev_sym/analysis/tracking.py", "the one "
     "definition, shared by the comparison and the sweeps"),
    ("a figure or a Markdown report", "maglev_sym/reports/", ""),
    ("a check of the generated C (float, ARM, PIL, analyzers, sanitizers, fuzzing)",
     "maglev_sym/embedded/", ""),
    ("a subcommand or an option of `maglev-sym`", "maglev_sym/cli/", "one module per "
     "subcommand (`NAME`, `HELP`, `add_parser`, `run`), listed in `cli.COMMANDS`; it imports "
     "its implementation inside its functions (`--help` loads no SymPy)"),
)


@dataclass(frozen=True)
class Module:
    name: str          # dotted
    path: Path
    layer: str         # first component below maglev_sym ("" for the top level)


def modules(pkg: Path = PKG) -> dict[str, Module]:
    """Every module of the package, by dotted name."""
    out = {}
    for f in sorted(pkg.rglob("*.py")):
        parts = list(f.relative_to(pkg.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(parts)
        out[name] = Module(name, f, f.relative_to(pkg).parts[0] if f.parent != pkg else "")
    return out


def _resolve(mod: Module, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.name.split(".") if mod.path.name == "__init__.py" else mod.name.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(mod: Module, mods: dict[str, Module]):
    """``(target module, line, lazy)`` of every import of a package module in ``mod``
    (anywhere: module level and inside functions; lazy = inside a function)."""
    tree = ast.parse(mod.path.read_text(), filename=str(mod.path))
    lazy_nodes = {id(n) for f in ast.walk(tree)
                  if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                  for n in ast.walk(f) if isinstance(n, (ast.Import, ast.ImportFrom))}
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(mod, node)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                       for a in node.names]
        for t in targets:
            if t in mods and t != mod.name:
                yield t, node.lineno, id(node) in lazy_nodes


def layer_edges(mods: dict[str, Module]) -> dict[str, set[str]]:
    """layer -> the other layers its modules import."""
    out = {lay: set() for lay in LAYERS}
    for m in mods.values():
        for t, _, _ in imports(m, mods):
            lt = mods[t].layer
            if m.layer in out and lt != m.layer and lt:
                out[m.layer].add(lt)
    return out


def role(layer: str) -> str:
    """The first sentence of the layer's package docstring (or module docstring)."""
    p = PKG / layer / "__init__.py"
    doc = ast.get_docstring(ast.parse(p.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    first = re.sub(r":\w+:`~?\.?([^`]+)`", r"`\1`", first).replace("``", "`")
    return first.split(". ")[0].rstrip(".") + "."


#: registry members: a module defining one of these at its top level is an entry of its
#: layer's registry (one per plant, one per controller); the map names the registry, not
#: each entry, so that a controller dropped in as one file leaves the map unchanged
REGISTRY_NAMES = {"PLANT": "plant", "CONTROLLER": "controller"}


def registry_entry(mod: Module) -> str | None:
    """``"plant"`` / ``"controller"`` if ``mod`` is an entry of a registry, else None."""
    tree = ast.parse(mod.path.read_text(), filename=str(mod.path))
    for node in tree.body:
        if isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Name) and t.id in REGISTRY_NAMES:
                    return REGISTRY_NAMES[t.id]
    return None


def _module_list(mods: dict[str, Module], lay: str, svg: bool = False) -> str:
    """The modules of a layer (below the layer package; the SVG: last component, no
    ``__init__``); the entries of a registry as one item."""
    names, entries = [], set()
    for m in mods.values():
        if m.layer != lay or (svg and m.name.count(".") < 2):
            continue
        kind = registry_entry(m)
        if kind:
            entries.add(kind)
        elif svg:
            names.append(m.name.split(".")[-1])
        else:
            names.append(m.name.split(".", 2)[2] if m.name.count(".") > 1 else "__init__")
    items = [n if svg else f"`{n}`" for n in sorted(names)]
    return ", ".join(items + [f"one module per {k}" for k in sorted(entries)])


def render_markdown(mods: dict[str, Module]) -> str:
    edges = layer_edges(mods)
    L = ["# Architecture: the layers of maglev_sym", "",
         "<!-- Generated by `make architecture` (docs/site/architecture.py) from the import "
         "graph -- do not edit. tests/test_layout.py fails when it is stale. -->", "",
         "![the layers, lowest at the bottom](architecture.svg)", "",
         "The package is a stack of layers. A module imports only modules of its own layer "
         "and of the layers below it, never one above, and no import cycle exists anywhere "
         "(imports inside functions count: `tests/test_layout.py`). The top level holds only "
         "the public API (`maglev_sym/__init__.py`) and `__main__.py`.", "",
         "A newcomer meets the pipeline in order:", ""]
    for stage, layers in STAGES:
        L.append(f"* **{stage}**: " + ", ".join(f"`{lay}/`" for lay in layers))
    L += ["", "## The layers, lowest first", "",
          "| layer | what it is | modules | imports |", "|---|---|---|---|"]
    for lay in LAYERS:
        below = ", ".join(f"`{e}`" for e in LAYERS if e in edges[lay]) or "-"
        L.append(f"| `{lay}/` | {role(lay)} | {_module_list(mods, lay)} | {below} |")
    L += ["", "## Where a change goes", "", "| to ... | edit | notes |", "|---|---|---|"]
    for what, where, note in CHANGES:
        L.append(f"| {what} | `{where}` | {note} |")
    L += ["", "Imports of third-party libraries may be made where they are used (e.g. "
          "`matplotlib.pyplot` only when a figure is drawn, the optional pandas, pyarrow, "
          "Dask); imports of the package's own modules are made at module level, except in "
          "`cli/`, whose subcommands load their implementation when they run (so that "
          "`--help` and `--version` stay fast).", ""]
    return "\n".join(L)


def render_svg(mods: dict[str, Module]) -> str:
    """The layers as a stack of boxes (lowest at the bottom), each with its modules and the
    layers it imports; deterministic text (no timestamps, fixed order)."""
    edges = layer_edges(mods)
    width, row, pad = 980, 46, 10
    height = pad * 2 + row * len(LAYERS) + 30
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}" font-family="DejaVu Sans, Arial, sans-serif">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{pad}" y="22" font-size="15" font-weight="bold">maglev_sym: layers '
           'import only downward (lowest at the bottom)</text>']
    palette = ("#e8f1fb", "#fdf3e3")
    for i, lay in enumerate(LAYERS):
        y = height - pad - row * (i + 1)
        text = _module_list(mods, lay, svg=True) or "(one module: the package itself)"
        if len(text) > 118:
            text = text[:115] + "..."
        below = " ".join(e for e in LAYERS if e in edges[lay])
        out += [f'<rect x="{pad}" y="{y}" width="{width - 2 * pad}" height="{row - 6}" '
                f'rx="6" fill="{palette[i % 2]}" stroke="#7a8ca3"/>',
                f'<text x="{pad + 10}" y="{y + 18}" font-size="14" font-weight="bold">'
                f'{escape(lay)}/</text>',
                f'<text x="{pad + 120}" y="{y + 18}" font-size="11">{escape(text)}</text>',
                f'<text x="{pad + 120}" y="{y + 34}" font-size="10" fill="#555">imports: '
                f'{escape(below or "(nothing of the package)")}</text>']
    out.append("</svg>")
    return "\n".join(out) + "\n"


def outputs(root: Path = ROOT) -> dict[Path, str]:
    """``{path: text}`` of the two generated files."""
    mods = modules(root / "maglev_sym")
    return {root / "docs" / "ARCHITECTURE.md": render_markdown(mods),
            root / "docs" / "architecture.svg": render_svg(mods)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a file is stale")
    args = ap.parse_args(argv)
    stale = []
    for path, text in outputs().items():
        if path.is_file() and path.read_text() == text:
            continue
        if args.check:
            stale.append(path)
            continue
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        print(f"wrote {path.relative_to(ROOT)}")
    for path in stale:
        print(f"{path.relative_to(ROOT)} is stale: run `make architecture`", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
