"""The firmware API's header and source of one plant in one precision (the *render* stage)."""

from __future__ import annotations

from ...spec.vectors import c_range_helpers
from ..banner import BANNER, GENERATOR, ieee_guard
from ..c_printer import DOUBLE, FLOAT
from ..target import Target
from .helpers_c import gap_min, range_helpers, sample_lines, source_macros, vector_helpers
from .names import FwNames, fw_names, struct_lines
from .observer_c import observer_functions, observer_struct
from .oscillator import oscillator_lines, oscillator_prototypes, oscillator_struct
from .plant_c import plant_lines, plant_prototype
from .step import all_controllers, controller_lines, ctx_struct, nout, prototypes

__all__ = ["render_firmware", "render_fw_header", "render_fw_source"]


def render_fw_header(n: FwNames, dhash: str) -> str:
    """The header ``<stem>_fw.h`` / ``<stem>_fw_f32.h``."""
    guard = n.stem.upper() + "_H"
    L = [BANNER.format(gen=GENERATOR, h=dhash).rstrip("\n"), f"#ifndef {guard}",
         f"#define {guard}", "", "#include <stddef.h>", "#include <stdint.h>",
         f'#include "{n.api_header}"', "", "#ifdef __cplusplus", 'extern "C" {', "#endif", "",
         f"/* The firmware API of the {n.plant.title} ({n.T}): per controller, init once,",
         " * step once per sample with the measurements, reset; docs/FIRMWARE_STEP.md.",
         " * Every function returns a status (<PREFIX>OK or an error code of the checked API);",
         " * on an error nothing is written: u untouched, the context unchanged. */", ""]
    L += struct_lines(n) + observer_struct(n) + oscillator_struct(n)
    for c in all_controllers():
        L += ctx_struct(n, c)
    for c in all_controllers():
        L += prototypes(n, c)
    L += oscillator_prototypes(n)
    if n.prec is DOUBLE:
        L += plant_prototype(n)
    L += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]
    return "\n".join(L)


def render_fw_source(n: FwNames, dhash: str) -> str:
    """The source ``<stem>_fw.c`` / ``<stem>_fw_f32.c``."""
    h = n.h
    L = [BANNER.format(gen=GENERATOR, h=dhash).rstrip("\n"), "#include <float.h>",
         "#include <math.h>", "#include <stddef.h>", "#include <stdint.h>", "#include <string.h>",
         f'#include "{n.stem}.h"', "", *ieee_guard(f"{n.stem}.c"),
         *source_macros(n, all_controllers(), lambda c: nout(n.plant, c)),
         "/* ---- input validation (printed from the declared constraints) ---- */",
         c_range_helpers(n.prec, h)]
    kinds = Target(n.plant, n.prec).kinds
    done = set()
    for key in ["plant"] + [c.name for c in all_controllers()]:
        k = kinds[key]
        if k.check and k.check not in done:
            done.add(k.check)
            L.append(k.vector.c_validator(n.prec, h, k.size_macro))
    L += vector_helpers(n, any(c.states for c in all_controllers()))
    L += range_helpers(n) + observer_functions(n) + sample_lines(n)
    for c in all_controllers():
        L += controller_lines(n, c)
    L += oscillator_lines(n)
    if n.prec is DOUBLE:
        L += plant_lines(n, gap_min(n))
    return "\n".join(L)


def render_firmware(plant, dhash: str) -> dict[str, str]:
    """The firmware API files of ``plant`` (both precisions), as ``{file name: text}``."""
    files = {}
    for prec in (DOUBLE, FLOAT):
        n = fw_names(plant, prec)
        files[f"{n.stem}.h"] = render_fw_header(n, dhash)
        files[f"{n.stem}.c"] = render_fw_source(n, dhash)
    return files

