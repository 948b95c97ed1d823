"""The generated beam-balance C API as the embedded checks see it.

Every harness and every Python list of this package takes the functions, their
argument kinds, output counts and nominal values from here, that is from the default
plant's ``generated/manifest.json`` and the ``<PREFIX>DEFAULT_<kind>`` initializers of
its header -- never from a list typed in this package.  Files are selected by the
default plant's ``file_stem`` (``maglev``), so other plants' files in ``generated/``
(``ball*.c`` ...) are ignored.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..codegen.kinds import arg_kinds
from ..plants import default_plant, plants
from ..runtime.bindings import manifest_path
from .toolchain import generated_dir

__all__ = ["ApiFunction", "plant", "manifest", "functions", "function_names", "function",
           "sources", "generated", "plant_api_sources", "header_defaults", "controller_kinds",
           "reference_kinds",
           "per_point_kinds", "parameter_kinds", "vector_kinds"]


@dataclass(frozen=True)
class ApiFunction:
    """One public function of the manifest (``name`` without the prefix)."""

    name: str
    args: tuple[str, ...]  # argument kinds (keys of the manifest's "vectors")
    lengths: tuple[int, ...]
    outputs: tuple[str, ...]

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    def arg(self, kind: str) -> int:
        """Index of the first argument of ``kind`` (ValueError if there is none)."""
        return self.args.index(kind)


def plant():
    """The plant whose API the harnesses test (the default plant, prefix ``maglev_``)."""
    return default_plant()


def _g(g: Path | None) -> Path:
    return Path(g) if g is not None else generated_dir()


def generated(g: Path | None = None) -> Path:
    """The generated folder in use: ``g``, else ``generated/``."""
    return _g(g)


def plant_api_sources(g: Path | None = None) -> list[Path]:
    """Every plant's double and float API and firmware API sources present in ``g`` (the C
    that goes into firmware; the simulators and CasADi files are host-only), default plant
    first."""
    g = _g(g)
    stems = [plant().file_stem] + sorted({p.file_stem for p in plants().values()}
                                         - {plant().file_stem})
    return [f for s in stems for f in (g / f"{s}.c", g / f"{s}_f32.c", g / f"{s}_fw.c",
                                        g / f"{s}_fw_f32.c") if f.is_file()]


def manifest(g: Path | None = None) -> dict:
    """The default plant's manifest in ``g`` (default ``generated/``)."""
    return json.loads(manifest_path(_g(g), plant()).read_text())


def functions(g: Path | None = None) -> list[ApiFunction]:
    """The public functions, in the manifest's order (the X-macro's order)."""
    m = manifest(g)
    pre = m["prefix"]
    return [ApiFunction(f["name"][len(pre):], tuple(f["args"]),
                        tuple(i["length"] for i in f["inputs"]), tuple(f["outputs"]))
            for f in m["functions"]]


def function_names(g: Path | None = None) -> list[str]:
    return [f.name for f in functions(g)]


def function(name: str, g: Path | None = None) -> ApiFunction:
    for f in functions(g):
        if f.name == name:
            return f
    raise KeyError(name)


def sources(g: Path | None = None) -> dict[str, Path]:
    """``{"double": maglev.c, "float": maglev_f32.c, "sim": maglev_sim.c}`` and headers."""
    g, stem = _g(g), plant().file_stem
    return {"double": g / f"{stem}.c", "float": g / f"{stem}_f32.c", "sim": g / f"{stem}_sim.c",
            "double_h": g / f"{stem}.h", "float_h": g / f"{stem}_f32.h",
            "sim_h": g / f"{stem}_sim.h"}


_LIT = re.compile(r"\(?\s*([-+0-9.eE]+)[fF]?\s*\)?")


def header_defaults(g: Path | None = None) -> dict[str, list[float]]:
    """``{kind: values}`` parsed from the double header's ``<PREFIX>DEFAULT_<kind>``."""
    text = sources(g)["double_h"].read_text()
    mp = plant().macro_prefix
    out = {}
    for m in re.finditer(rf"^#define {mp}DEFAULT_(\w+) \{{(.*)\}}\s*$", text, re.M):
        out[m.group(1)] = [math.inf if v.strip().endswith(f"{mp}NO_LIMIT")  # a limit: none
                           else float(_LIT.fullmatch(v.strip()).group(1))
                           for v in m.group(2).split(",")]
    return out


def tick_function_names(g: Path | None = None) -> list[str]:
    """The tick-count time entry points (``ref_<name>_ticks``), without the prefix, in the
    order of the header's ``MAGLEV_FOR_EACH_TICK_FUNCTION``."""
    m = manifest(g)
    return [f["name"].removeprefix(m["prefix"]) for f in m.get("tick_functions", [])]


def controller_kinds(g: Path | None = None) -> list[str]:
    """Kinds that are a controller's gain vector (registry order)."""
    return [c["gains"] for c in manifest(g)["controllers"]]


def reference_kinds(g: Path | None = None) -> list[str]:
    """Kinds that are a reference's parameter vector."""
    return [r["name"] for r in manifest(g)["references"]]


def vector_kinds(g: Path | None = None) -> dict:
    """The manifest's ``vectors`` (length, size macro, validated, fields)."""
    return manifest(g)["vectors"]


def parameter_kinds(g: Path | None = None) -> list[str]:
    """Kinds that are parameters of a call, constant along a run: the plant's parameter
    vector (``plant``, ``plant_ctrl``), every controller's gains, every reference's
    parameters and the limits (``umax``, ``limits``: the vectors admitting +inf)."""
    kinds = arg_kinds(plant())
    ctrl_ref = set(controller_kinds(g)) | set(reference_kinds(g))
    return [k for k in vector_kinds(g) if k in ctrl_ref or kinds[k].vector is plant().params
            or (kinds[k].vector is not None and not kinds[k].vector.finite_required)]


def per_point_kinds(g: Path | None = None) -> list[str]:
    """Kinds that vary from point to point along a trajectory (state, input, flat
    coordinates, time, reference derivatives): every kind that is not a parameter."""
    par = set(parameter_kinds(g))
    return [k for k in vector_kinds(g) if k not in par]
