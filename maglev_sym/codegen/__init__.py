"""Code generation pipeline: derive -> specify -> render -> write.

Each stage is callable on its own::

    specs = function_specs()        # specify: the derivation as functions to generate
    files = render_all(specs)       # render: {file name: C text}
    write_files(files, "generated") # write

``generate(outdir)`` runs them all; compiling and loading are in
:mod:`maglev_sym.build` and :mod:`maglev_sym.bindings`.
"""

from __future__ import annotations

from pathlib import Path

from .render import render_all
from .spec import function_specs

__all__ = ["function_specs", "render_all", "write_files", "generate"]


def write_files(files: dict[str, str], outdir: str | Path) -> list[Path]:
    """Write rendered files into ``outdir`` (created if needed); return their paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in sorted(files.items()):
        p = out / name
        p.write_text(text, encoding="utf-8", newline="\n")
        paths.append(p)
    return paths


def generate(outdir: str | Path = "generated") -> list[Path]:
    """Run the whole generator into ``outdir``."""
    return write_files(render_all(function_specs()), outdir)
