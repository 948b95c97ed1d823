"""Render every generated file of a plant: API (double, float), simulator, CasADi ABI, manifest.

This is the *render* stage.  Output is deterministic: no timestamps, stable
ordering, fixed float formatting, so that regenerating is byte-identical.
"""


from __future__ import annotations

from ..plants import default_plant, plants
from .banner import BANNER, GENERATOR, derivation_hash, ieee_guard
from .c_printer import FLOAT
from .casadi_abi import render_casadi_abi  # CasADi's external-function ABI (casadi.external)
from .cmake import render_package
from .firmware import render_firmware
from .function_spec import FunctionSpec
from .functions import function_specs
from .header import render_header
from .manifest import render_manifest
from .simulator.render import render_simulator
from .source import render_source

__all__ = ["render_all", "render_plant"]


def render_plant(plant, specs: list[FunctionSpec] | None = None) -> dict[str, str]:
    """The generated files of one plant, as ``{file name: text}``."""

    specs = list(specs if specs is not None else function_specs(plant))
    dhash = derivation_hash(specs)
    stem = plant.file_stem
    suffix = "" if plant.name == default_plant().name else f"_{plant.name}"
    functions: dict = {}  # one CasADi function per spec, printed in both precisions
    files = {
        f"{stem}.h": render_header(specs, dhash, plant=plant),
        f"{stem}.c": render_source(specs, dhash, plant=plant, functions=functions),
        f"{stem}_f32.h": render_header(specs, dhash, FLOAT, plant=plant),
        f"{stem}_f32.c": render_source(specs, dhash, FLOAT, plant=plant, functions=functions),
        f"manifest{suffix}.json": render_manifest(specs, dhash, plant=plant),
    }
    files.update(render_simulator(plant, specs, BANNER.format(gen=GENERATOR, h=dhash),
                                  ieee_guard(f"{stem}_sim.c")))

    files.update(render_casadi_abi(plant, specs, dhash))
    files.update(render_firmware(plant, dhash))  # init / step / reset per controller
    return files


def render_all(specs: list[FunctionSpec] | None = None) -> dict[str, str]:
    """All generated files, as ``{file name: text}``: every plant, and the CMake package.

    ``specs`` replaces the default plant's function list (tests render variants).
    """
    files = {}
    for p in plants().values():
        files.update(render_plant(p, specs if p is default_plant() else None))
    files.update(render_package())  # CMakeLists.txt, package config, pkg-config, toolchains
    return files
