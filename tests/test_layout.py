"""The package layout: no import cycle, no private names across modules, ctypes only in the
bindings, small modules, the CLI lists the registry, plots force no backend.

Static checks read the source with :mod:`ast` (nothing is imported).  The exception sets
below are temporary and documented: modules owned by work in progress elsewhere (listed to
the lead); each entry must still be true, so a fixed module fails the test until it is
removed from the set.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "maglev_sym"
MAX_LINES = 520

#: modules that still import ctypes besides maglev_sym/runtime/bindings.py (the embedded harnesses,
#: being rewritten; reported to the lead)
CTYPES_EXCEPTIONS: set[str] = set()
#: modules still longer than MAX_LINES (not owned by this change; reported to the lead)
LONG_EXCEPTIONS: set[str] = {
    "maglev_sym.embedded.pil",  # 523 lines after the tick-count PIL checks: split due
}
#: (importer, imported private name) pairs still present (reported to the lead)
PRIVATE_EXCEPTIONS: set[tuple[str, str]] = set()


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(importer: str, node: ast.ImportFrom) -> str | None:
    """Absolute module name of ``from X import ...`` (None outside maglev_sym)."""
    if node.level == 0:
        base = node.module or ""
    else:
        pkg = importer if _is_package(importer) else importer.rpartition(".")[0]
        for _ in range(node.level - 1):
            pkg = pkg.rpartition(".")[0]
        base = f"{pkg}.{node.module}" if node.module else pkg
    return base if base.split(".")[0] == "maglev_sym" else None


def _targets(importer: str, node) -> list[str]:
    """maglev_sym modules whose body an import statement needs.

    ``from P import sub`` needs the submodule only (its package P is a parent, already being
    imported); ``from M import name`` needs M, which must define ``name``.
    """
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name in MODULES]
    base = _resolve(importer, node)
    if base is None:
        return []
    out = []
    for a in node.names:
        sub = f"{base}.{a.name}"
        out.append(sub if sub in MODULES else base)
    return [m for m in out if m in MODULES]


def _top_level_imports(tree: ast.Module):
    """Import statements executed at import time (module body, incl. if/try blocks)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.If, ast.Try)):
            for block in ("body", "orelse", "finalbody"):
                stack.extend(getattr(node, block, []))
            for h in getattr(node, "handlers", []):
                stack.extend(h.body)


def _tree(name: str) -> ast.Module:
    return ast.parse(MODULES[name].read_text(), filename=str(MODULES[name]))


def import_graph() -> dict[str, set[str]]:
    """Module-level import edges among maglev_sym modules."""
    graph = {}
    for name in MODULES:
        edges = set()
        for node in _top_level_imports(_tree(name)):
            edges.update(t for t in _targets(name, node) if t != name)
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (a list of modules, first == last), or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_cycle_and_accepts_a_dag():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_import_targets_resolve_relative_imports():
    node = ast.parse("from ..controllers import controllers, base").body[0]
    assert _targets("maglev_sym.sweeps.blocks", node) == ["maglev_sym.controllers",
                                                          "maglev_sym.controllers.base"]
    node = ast.parse("from . import blocks").body[0]
    assert _targets("maglev_sym.sweeps.backends", node) == ["maglev_sym.sweeps.blocks"]
    assert _targets("maglev_sym.sweeps", ast.parse("from .run import run_sweep").body[0]) == [
        "maglev_sym.sweeps.run"]


def test_no_import_cycle_among_package_modules():
    graph = import_graph()
    assert len(graph) > 30 and graph["maglev_sym.cli"] is not None
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def _private_imports():
    for name in MODULES:
        for node in ast.walk(_tree(name)):
            if isinstance(node, ast.ImportFrom) and _resolve(name, node) is not None:
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        yield name, a.name


def test_no_module_imports_a_private_name_of_another():
    found = set(_private_imports())
    assert found - PRIVATE_EXCEPTIONS == set()
    assert PRIVATE_EXCEPTIONS - found == set(), "fixed: remove from PRIVATE_EXCEPTIONS"


def _imports_ctypes(name: str) -> bool:
    for node in ast.walk(_tree(name)):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "ctypes"
                                                for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and node.level == 0 and \
                (node.module or "").split(".")[0] == "ctypes":
            return True
    return False


def test_ctypes_only_in_the_bindings():
    users = {n for n in MODULES if _imports_ctypes(n)}
    assert "maglev_sym.runtime.bindings" in users  # the checker sees it where it is
    # bindings_limits: the *_limited and *_ticks entry points (uint32_t ticks), same rules
    assert users - {"maglev_sym.runtime.bindings", "maglev_sym.runtime.bindings_limits"} - CTYPES_EXCEPTIONS \
        == set()
    assert CTYPES_EXCEPTIONS - users == set(), "fixed: remove from CTYPES_EXCEPTIONS"


def test_no_module_over_the_line_limit():
    long = {n for n, p in MODULES.items() if len(p.read_text().splitlines()) > MAX_LINES}
    assert long - LONG_EXCEPTIONS == set()
    assert LONG_EXCEPTIONS - long == set(), "fixed: remove from LONG_EXCEPTIONS"


def test_every_registered_controller_is_in_simulate_help():
    from maglev_sym.controllers import controllers

    p = subprocess.run([sys.executable, "-m", "maglev_sym", "simulate", "--help"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0
    choices = p.stdout.split("--controller {", 1)[1].split("}", 1)[0].split(",")
    assert choices == list(controllers())


def test_importing_plots_forces_no_backend():
    code = ("import sys, matplotlib, maglev_sym.reports.plots, maglev_sym.reports.sweep_figures; "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    env = dict(os.environ, MPLBACKEND="svg")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["svg", "False"]


@pytest.fixture(scope="module")
def short_run():
    from maglev_sym.runtime.simulation import simulate

    return simulate("nested", "sine", (0.4, 0.0, 5.4655), t_final=0.2)


def test_plot_functions_return_the_figure_and_draw_into_given_axes(short_run, tmp_path):
    from matplotlib.figure import Figure

    from maglev_sym.reports import plots

    runs = [("nested", short_run, {"color": "C0"})]
    fig = Figure()
    ax = fig.subplots()
    assert plots.plot_input(runs, ax=ax) is fig and len(ax.lines) == 1
    fig2 = Figure()
    a2 = fig2.subplots(2, 1)
    assert plots.plot_tracking(runs, axes=a2) is fig2 and len(a2[1].lines) == 1
    assert not list(tmp_path.iterdir())  # no path: no file
    out = plots.plot_run(short_run, tmp_path / "run.png", title="t")
    assert isinstance(out, Figure) and (tmp_path / "run.png").stat().st_size > 10_000
