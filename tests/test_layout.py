"""The package layout: layers that import only downward, no import cycle (imports inside
functions count), no shim, small modules and functions, ctypes only in the bindings, a
generated map that is up to date, the CLI lists the registry, plots force no backend.

Static checks read the source with :mod:`ast` (nothing is imported).  The layers and their
order are declared once, in docs/site/architecture.py (which draws docs/ARCHITECTURE.md
from the same graph); the rules are here.  The exception sets below are temporary: modules
being rewritten on another branch; each entry must still be true, so a fixed module fails
the test until it is removed from its set.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "docs" / "site"))
import architecture as arch  # noqa: E402

MODULES = arch.modules()
MAX_LINES = 400
MAX_FUNCTION_LINES = 80



def _graph(mods=MODULES) -> dict[str, set[str]]:
    return {name: {t for t, _, _ in arch.imports(m, mods)} for name, m in mods.items()}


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


def _is_parent(importer: str, target: str) -> bool:
    return importer.startswith(target + ".")


def test_cycle_finder_finds_a_cycle_and_accepts_a_dag():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def _fake_package(tmp_path, files: dict[str, str]):
    for rel, text in files.items():
        f = tmp_path / "maglev_sym" / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return arch.modules(tmp_path / "maglev_sym")


def test_the_graph_sees_imports_inside_functions_and_relative_imports(tmp_path):
    """Kills a reader of module-level imports only (an import moved into a function to
    dodge a cycle is still a cycle) and a wrong resolution of relative imports."""
    mods = _fake_package(tmp_path, {
        "__init__.py": "", "spec/__init__.py": "", "spec/a.py": "def f():\n    from . import b\n",
        "spec/b.py": "from .a import f\n", "cli/__init__.py": "from ..spec import a\n"})
    g = _graph(mods)
    assert g["maglev_sym.spec.a"] == {"maglev_sym.spec.b"}
    assert find_cycle(g) == ["maglev_sym.spec.a", "maglev_sym.spec.b", "maglev_sym.spec.a"]
    assert g["maglev_sym.cli"] == {"maglev_sym.spec.a"}
    lazy = [(t, lz) for t, _, lz in arch.imports(mods["maglev_sym.spec.a"], mods)]
    assert lazy == [("maglev_sym.spec.b", True)]


def test_the_top_level_holds_only_the_public_api_and_main():
    top = sorted(p.name for p in (ROOT / "maglev_sym").glob("*.py"))
    assert top == ["__init__.py", "__main__.py"]


def test_every_package_is_a_declared_layer_and_every_layer_exists():
    found = {m.layer for m in MODULES.values() if m.layer}
    assert found == set(arch.LAYERS), (found ^ set(arch.LAYERS))


def _upward(mods=MODULES):
    order = {lay: i for i, lay in enumerate(arch.LAYERS)}
    for name, m in mods.items():
        if not m.layer or name.endswith(".__main__"):
            continue  # the top level (the public API) and entry points may import any layer
        for t, line, _ in arch.imports(m, mods):
            lt = mods[t].layer
            if _is_parent(name, t):
                continue  # a package's own __init__ is imported with any of its modules
            if not lt or order[lt] > order[m.layer]:
                yield f"{name}:{line}: {m.layer} imports {t} ({lt or 'top'})"


def test_layers_import_only_downward():
    """Kills an import of a higher layer, or of the top-level API, from any module
    (anywhere in it: functions included)."""
    assert list(_upward()) == []


def test_the_layer_check_fails_on_an_upward_import(tmp_path):
    mods = _fake_package(tmp_path, {
        "__init__.py": "", "spec/__init__.py": "def f():\n    from ..cli import main\n",
        "cli/__init__.py": "def main():\n    pass\n"})
    assert len(list(_upward(mods))) == 1


def test_no_import_cycle_among_package_modules():
    graph = {n: {t for t in e if not _is_parent(n, t)} for n, e in _graph().items()}
    assert len(graph) > 30
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def _lazy_internal_imports():
    for name, m in MODULES.items():
        if m.layer == "cli":
            continue  # a subcommand loads its implementation when it runs (fast --help)
        if any(lazy for _, _, lazy in arch.imports(m, MODULES)):
            yield name


def test_package_modules_are_imported_at_module_level():
    """Only the CLI (and third-party libraries) may import inside a function."""
    found = set(_lazy_internal_imports())
    assert found == set()


def _is_shim(path: Path) -> bool:
    """A module that only re-exports: no definition of its own, or a star import."""
    tree = ast.parse(path.read_text())
    if any(isinstance(n, ast.ImportFrom) and any(a.name == "*" for a in n.names)
           for n in ast.walk(tree)):
        return True
    if path.name in ("__init__.py", "__main__.py"):
        return False
    own = [n for n in tree.body if not isinstance(n, (ast.Import, ast.ImportFrom, ast.Expr))
           and not (isinstance(n, ast.Assign) and any(
               isinstance(t, ast.Name) and t.id == "__all__" for t in n.targets))]
    return not own


def test_no_compatibility_shim(tmp_path):
    shims = [n for n, m in MODULES.items() if _is_shim(m.path)]
    assert shims == []
    fake = tmp_path / "old.py"
    fake.write_text('"""Compatibility."""\nfrom .new import *  # noqa\n')
    assert _is_shim(fake)
    fake.write_text('"""Moved."""\nfrom .new import a, b\n__all__ = ["a", "b"]\n')
    assert _is_shim(fake)


def _private_imports():
    for name, m in MODULES.items():
        for node in ast.walk(ast.parse(m.path.read_text())):
            if isinstance(node, ast.ImportFrom) and (
                    node.level or (node.module or "").startswith("maglev_sym")):
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        yield name, a.name


def test_no_module_imports_a_private_name_of_another():
    found = set(_private_imports())
    assert found == set()


def _imports_ctypes(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "ctypes"
                                                for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and node.level == 0 and \
                (node.module or "").split(".")[0] == "ctypes":
            return True
    return False


def test_ctypes_only_in_the_bindings():
    users = {n for n, m in MODULES.items() if _imports_ctypes(m.path)}
    assert "maglev_sym.runtime.bindings" in users  # the checker sees it where it is
    # c_memory: the arrays and log blocks the bindings' calls read and write;
    # firmware_bindings: the firmware API's structs and contexts (generated/<stem>_fw.c)
    assert users - {"maglev_sym.runtime.bindings", "maglev_sym.runtime.c_memory",
                    "maglev_sym.runtime.firmware_bindings"} == set()


def test_no_module_over_the_line_limit():
    long = {n for n, m in MODULES.items() if len(m.path.read_text().splitlines()) > MAX_LINES}
    assert long == set()


def function_lengths(path: Path):
    """``(name, lines)`` of every function of ``path``: its lines from the decorator or
    ``def`` to its end, without its docstring (a numpydoc docstring is not code)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            start = min([d.lineno for d in node.decorator_list] + [node.lineno])
            n = node.end_lineno - start + 1
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(
                    getattr(body[0], "value", None), ast.Constant) and isinstance(
                    body[0].value.value, str):
                n -= body[0].end_lineno - body[0].lineno + 1
            yield node.name, n


def test_function_lengths_count_code_not_docstrings(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('def f():\n    """Doc.\n\n    More.\n    """\n    return 1\n')
    assert list(function_lengths(f)) == [("f", 2)]


def test_no_function_over_the_line_limit():
    long = {(n, f) for n, m in MODULES.items() for f, k in function_lengths(m.path)
            if k > MAX_FUNCTION_LINES}
    assert long == set()


def test_the_architecture_map_is_generated_and_up_to_date():
    """docs/ARCHITECTURE.md and docs/architecture.svg equal what `make architecture` writes
    from today's import graph (kills a hand edit, and a map left behind by a move)."""
    for path, text in arch.outputs(ROOT).items():
        assert path.read_text() == text, f"{path.name} is stale: run `make architecture`"
    for _, where, _ in arch.CHANGES:
        assert (ROOT / where).exists(), where


def test_every_registered_controller_is_in_simulate_help():
    from maglev_sym.controllers import controllers

    p = subprocess.run([sys.executable, "-m", "maglev_sym", "simulate", "--help"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0
    choices = p.stdout.split("--controller {", 1)[1].split("}", 1)[0].split(",")
    assert choices == list(controllers())


def test_importing_plots_forces_no_backend():
    code = ("import sys, matplotlib, maglev_sym.reports.plots, maglev_sym.reports.sweep_figures; "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    env = dict(os.environ, MPLBACKEND="svg")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=600)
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
