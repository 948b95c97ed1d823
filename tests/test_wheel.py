"""The wheel (issue 14 items 1 and 8): built from a copy of the checkout, installed into a
fresh virtual environment, run from another folder with no C compiler on PATH.

The fresh venv gets the wheel and, as its dependencies, the distributions that the wheel's
``Requires-Dist`` (no extras) names, transitively, linked from the environment running the
tests (offline and fast; pip checks that they satisfy the wheel's requirements).  Nothing
else: no checkout, no ``PYTHONPATH``, no ``$CC``, ``PATH`` = the venv's ``bin`` only and an
empty ``HOME``.  Results are compared with the checkout's own run of the same command.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement

from maglev_sym.plants import plants

REPO = Path(__file__).resolve().parent.parent
CLI_ARGS = ["simulate", "--controller", "nested", "--reference", "sine", "--t-final", "0.5",
            "--csv", "r.csv"]
#: the README's Python example (without the optional pandas call)
SNIPPET = """
import hashlib, json
import maglev_sym as ms
from maglev_sym.runtime.bindings import load_library
res = ms.simulate(controller="nested", reference="sine", x0=(0.4, 0.0, 5.4655),
                  t_final=16.0, dt=1e-3, backend="c")
print(json.dumps({"status": res.status, "t_stop": res.t_stop, "rows": len(res.t),
                  "x": hashlib.sha256(res.x.tobytes()).hexdigest(),
                  "u": hashlib.sha256(res.u.tobytes()).hexdigest(),
                  "library": str(load_library().path), "package": ms.__file__}))
"""
COMPILERS = ("cc", "gcc", "clang", "c99", "tcc", "x86_64-linux-gnu-gcc")


def _copy_checkout(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        if (REPO / rel).is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, dest / rel)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """``pip wheel`` of a copy of the checkout (git-tracked files only)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, out = tmp / "src", tmp / "dist"
    _copy_checkout(src)
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q",
                           "-w", str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = out.glob("maglev_sym-*.whl")
    return whl


def _dist_closure(requirements: list[str]) -> list[metadata.Distribution]:
    """Installed distributions satisfying ``requirements`` and their own, transitively."""
    seen, todo, out = set(), list(requirements), []
    while todo:
        req = Requirement(todo.pop())
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        name = req.name.lower().replace("_", "-")
        if name in seen:
            continue
        seen.add(name)
        dist = metadata.distribution(req.name)
        out.append(dist)
        todo.extend(dist.requires or [])
    return out


def _link_dependencies(requires: list[str], deps: Path) -> None:
    """Symlink each distribution's top-level files and folders (incl. its .dist-info) into deps."""
    deps.mkdir()
    for dist in _dist_closure(requires):
        root = Path(dist.locate_file(""))
        for top in {Path(str(f)).parts[0] for f in dist.files or []}:
            if top in ("..", "__pycache__") or (deps / top).exists():
                continue
            if (root / top).exists():
                (deps / top).symlink_to(root / top)


def _requires(whl: Path) -> list[str]:
    with zipfile.ZipFile(whl) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA")))
    return [line.split(":", 1)[1].strip() for line in meta.decode().splitlines()
            if line.startswith("Requires-Dist:")]


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv holding the wheel and its dependency closure (see the module docstring)."""
    root = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True,
                   timeout=300)
    py = root / "bin" / "python"
    purelib = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig."
                                   "get_paths()['purelib'])"], capture_output=True, text=True,
                                  check=True).stdout.strip())
    deps = root / "deps"
    _link_dependencies(_requires(wheel), deps)
    (purelib / "_maglev_sym_test_deps.pth").write_text(f"{deps}\n")
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                           "--no-index", str(wheel)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return root


def _bare_env(venv: Path, home: Path) -> dict:
    home.mkdir(exist_ok=True)
    env = {"PATH": str(venv / "bin"), "HOME": str(home), "LANG": "C.UTF-8", "MPLBACKEND": "Agg"}
    assert not any(shutil.which(c, path=env["PATH"]) for c in COMPILERS)
    return env


@pytest.mark.slow
def test_the_wheel_carries_license_types_script_generated_c_and_libraries(wheel):
    """Kills: a pure wheel (no prebuilt libraries, ``py3-none-any``), a wheel without the
    generated C or with a copy that differs from generated/, without LICENSE, py.typed or
    the console script, and scipy as a runtime dependency."""
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        assert f"{info}/licenses/LICENSE" in names
        assert "MIT License" in z.read(f"{info}/licenses/LICENSE").decode()
        assert "maglev_sym/py.typed" in names
        assert "maglev-sym = maglev_sym.cli:main" in z.read(f"{info}/entry_points.txt").decode()
        wheel_tags = z.read(f"{info}/WHEEL").decode()
        assert "Root-Is-Purelib: false" in wheel_tags and "-none-any" not in wheel_tags
        shipped = sorted(n.rsplit("/", 1)[1] for n in names
                         if n.startswith("maglev_sym/_data/generated/"))
        assert shipped == sorted(p.name for p in (REPO / "generated").iterdir() if p.is_file())
        for name in shipped:
            assert z.read(f"maglev_sym/_data/generated/{name}") == \
                (REPO / "generated" / name).read_bytes(), name
        libs = json.loads(z.read("maglev_sym/_data/lib/index.json"))["libraries"]
        # a double and a float library of every registered plant
        assert sorted(libs) == sorted(f"{p.file_stem}{v}" for p in plants().values()
                                      for v in ("", "_f32"))
        for entry in libs.values():
            assert z.read(f"maglev_sym/_data/lib/{entry['file']}")[:4] == b"\x7fELF"
        meta = z.read(f"{info}/METADATA").decode()
        assert "License-Expression: MIT" in meta
    assert not any(r.startswith("scipy") and "extra" not in r for r in _requires(wheel))


def _third_party_imports() -> set[str]:
    """Top-level names of the non-stdlib modules that maglev_sym's code imports (any level)."""
    found = set()
    for path in (REPO / "maglev_sym").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {"maglev_sym"}


def test_runtime_dependencies_are_what_the_package_imports():
    """Kills: a runtime dependency the package never imports (scipy, issue 14.8), and an
    import of a package that is neither a runtime dependency nor in an extra."""
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    runtime = {Requirement(r).name for r in project["dependencies"]}
    extras = {Requirement(r).name.split("[")[0]
              for reqs in project["optional-dependencies"].values() for r in reqs}
    extras |= {"distributed"}  # installed by dask[distributed]
    imported = _third_party_imports()
    assert runtime <= imported, runtime - imported
    assert imported <= runtime | extras, imported - runtime - extras
    assert "scipy" not in runtime


@pytest.mark.slow
def test_cli_and_readme_example_run_from_the_wheel_without_a_compiler(venv, tmp_path):
    """Kills: a wheel without generated/ (the FileNotFoundError of issue 14.1), a loader that
    compiles instead of using the prebuilt library (no compiler here), a loader that looks
    for the checkout, and prebuilt libraries that differ from the checkout's C (the CSV and
    the README example's trajectory must equal the checkout's, bit for bit)."""
    work, home = tmp_path / "elsewhere", tmp_path / "home"
    work.mkdir()
    env = _bare_env(venv, home)
    proc = subprocess.run([str(venv / "bin" / "maglev-sym"), *CLI_ARGS], cwd=work, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ref_dir = tmp_path / "checkout_run"
    ref_dir.mkdir()
    ref = subprocess.run([sys.executable, "-m", "maglev_sym", *CLI_ARGS], cwd=ref_dir,
                         env=dict(os.environ, PYTHONPATH=str(REPO)), capture_output=True,
                         text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    got, want = (work / "r.csv").read_text(), (ref_dir / "r.csv").read_text()
    assert got.splitlines()[0] == "t,x1,x2,x3,u,x1_ref" and len(got.splitlines()) == 502
    assert got == want

    proc = subprocess.run([str(venv / "bin" / "python"), "-c", SNIPPET], cwd=work, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    site = Path(sysconfig.get_paths()["purelib"]).name  # "site-packages"
    assert Path(out["package"]).is_relative_to(venv) and site in out["package"]
    assert Path(out["library"]).parent == Path(out["package"]).parent / "_data" / "lib"

    import maglev_sym as ms

    res = ms.simulate(controller="nested", reference="sine", x0=(0.4, 0.0, 5.4655),
                      t_final=16.0, dt=1e-3, backend="c")
    assert (out["status"], out["t_stop"], out["rows"]) == (res.status, res.t_stop, len(res.t))
    assert out["status"] == "completed" and np.isclose(out["t_stop"], 16.0)
    assert out["x"] == hashlib.sha256(res.x.tobytes()).hexdigest()
    assert out["u"] == hashlib.sha256(res.u.tobytes()).hexdigest()
    cache = home / ".cache" / "maglev_sym"
    assert not (cache.exists() and list(cache.glob("*.so")))  # nothing was compiled
