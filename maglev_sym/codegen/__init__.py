"""Code generation pipeline: derive -> specify -> render -> write.

Each stage is callable on its own::

    specs = function_specs(plant)   # specify: the derivation as functions to generate
    files = render_plant(plant)     # render: {file name: C text} (API, simulator, manifest)
    files = render_all()            # every registered plant, and the CMake file
    write_files(files, "generated") # write (each file to a temporary name, then renamed)

``generate(outdir)`` runs them all; compiling and loading are in
:mod:`maglev_sym.build` and :mod:`maglev_sym.bindings`.
"""

from __future__ import annotations

from pathlib import Path

from ..atomic_io import atomic_write_text
from .render import render_all, render_plant
from .spec import function_specs

__all__ = ["function_specs", "render_all", "render_plant", "write_files", "generate",
           "atomic_write_text"]


def write_files(files: dict[str, str], outdir: str | Path) -> list[Path]:
    """Write rendered files into ``outdir`` (created if needed); return their paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    return [atomic_write_text(out / name, text) for name, text in sorted(files.items())]


def generate(outdir: str | Path = "generated") -> list[Path]:
    """Run the whole generator into ``outdir``."""
    return write_files(render_all(), outdir)
