"""Code generation pipeline: derive -> specify -> render -> write.

Each stage is callable on its own::

    specs = function_specs(plant)   # specify: the derivation as functions to generate
    files = render_plant(plant)     # render: {file name: C text} (API, simulator, manifest)
    files = render_all()            # every registered plant, and the CMake file
    write_files(files, "generated") # write (each file to a temporary name, then renamed)

``generate(outdir)`` runs them all, the plants in parallel processes (each plant's files
depend on that plant's derivation only, so the output is the same as ``render_all()``'s);
compiling and loading are in :mod:`maglev_sym.runtime.build` and :mod:`maglev_sym.runtime.bindings`.
"""

from __future__ import annotations

import importlib

__all__ = ["function_specs", "render_all", "render_plant", "render_all_parallel", "write_files",
           "generate", "atomic_write_text"]

#: public name -> the module that defines it; imported on first use, so that importing
#: one stage (``maglev_sym.codegen.function_spec``, as the runtime's Python twin does)
#: does not load the C printers and CasADi
_HOME = {"function_specs": ".functions", "render_all": ".api", "render_plant": ".api",
         "render_all_parallel": ".pipeline", "write_files": ".pipeline",
         "generate": ".pipeline", "atomic_write_text": "..files.atomic_io"}


def __getattr__(name: str):
    """Import the module of a public name on its first use and keep the name here."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(home, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
