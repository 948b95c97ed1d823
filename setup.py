"""Wheel build hook: package generated/ and the libraries compiled from it.

Everything else is declared in pyproject.toml.  ``build_py`` copies ``generated/`` into
``maglev_sym/_data/generated/`` and compiles every plant's double and float library from
that copy into ``maglev_sym/_data/lib/`` (with ``maglev_sym.runtime.build.prebuild_libraries``, the
function the runtime cache uses; it records the SHA-256 of the sources and of each library,
which the loader checks).  The wheel is tagged ``py3-none-<platform>``: the libraries are loaded with
ctypes, so they depend on the platform but not on the Python version.

An editable install (``pip install -e .``) packages nothing: it runs on the checkout's
``generated/`` and compiles on first use.
"""

from __future__ import annotations

import importlib
import os
import shutil
import sys
import types
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

try:
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:  # setuptools < 70.1
    from wheel.bdist_wheel import bdist_wheel

ROOT = Path(__file__).resolve().parent


def _module(name: str):
    """``maglev_sym.<name>`` without running ``maglev_sym/__init__.py`` (no NumPy/SymPy here)."""
    if "maglev_sym" not in sys.modules:
        pkg = types.ModuleType("maglev_sym")
        pkg.__path__ = [str(ROOT / "maglev_sym")]
        sys.modules["maglev_sym"] = pkg
    return importlib.import_module(f"maglev_sym.{name}")


class BuildPyWithLibraries(build_py):
    """``build_py`` that also packages ``generated/`` and the prebuilt libraries."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        build, atomic_io = _module("runtime.build"), _module("files.atomic_io")
        src = ROOT / "generated"
        if not (src / "manifest.json").is_file():
            raise SystemExit(f"{src}/manifest.json is missing: run `make codegen` first")
        data = Path(self.build_lib) / "maglev_sym" / "_data"
        shutil.rmtree(data, ignore_errors=True)  # no library of an earlier build is left
        gen = data / "generated"
        gen.mkdir(parents=True, exist_ok=True)
        for f in sorted(src.iterdir()):
            if f.is_file():
                atomic_io.atomic_write_bytes(gen / f.name, f.read_bytes())
        index = build.prebuild_libraries(gen, data / "lib", cc=os.environ.get("CC") or None)
        for tag, entry in index["libraries"].items():
            self.announce(f"prebuilt {tag}: {entry['file']}", level=2)


class BinaryDistribution(Distribution):
    """Platform-specific contents (the prebuilt libraries): installed into platlib."""

    def has_ext_modules(self):
        return True


class PlatformWheel(bdist_wheel):
    """A platform wheel that runs on any Python 3 (``py3-none-<platform>``)."""

    def get_tag(self):
        _, _, plat = super().get_tag()
        return "py3", "none", plat


setup(distclass=BinaryDistribution,
      cmdclass={"build_py": BuildPyWithLibraries, "bdist_wheel": PlatformWheel})
