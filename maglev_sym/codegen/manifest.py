"""Render manifest.json: every generated function, its arguments, outputs and checks, the
vectors and the tools."""

from __future__ import annotations

import json

from ..controllers import controllers
from ..plants import default_plant
from ..references import REFERENCES
from ..spec.version import __version__
from .banner import GENERATOR
from .kinds import arg_kinds
from .target import status_codes, thresholds
from .ticks import TICK, tick_functions


def _vector_doc(vec) -> list[dict]:
    return [{"index": i, "name": f.name, "symbol": str(f.symbol), "unit": f.unit, "doc": f.doc,
             "default": f.default if f.default != float("inf") else "inf"}
            for i, f in enumerate(vec.fields)]


def render_manifest(specs, dhash, plant=None) -> str:
    import casadi
    import sympy


    plant = plant or default_plant()
    kinds = arg_kinds(plant)
    data = {
        "generator": GENERATOR,
        "maglev_sym": __version__,
        "plant": plant.name,
        "prefix": plant.prefix,
        "float_prefix": plant.float_prefix,
        "derivation_sha256": dhash,
        "tools": {"sympy": sympy.__version__, "casadi": casadi.__version__},
        "status_codes": {name: {"value": val, "meaning": doc}
                         for name, val, doc in status_codes(plant)},
        "thresholds": {name: val for name, (val, _) in thresholds(plant).items()},
        "vectors": {k.key: {"length": len(k), "size_macro": k.size_macro,
                            "validated": bool(k.check),
                            "fields": _vector_doc(k.vector) if k.vector is not None else None}
                    for k in kinds.values()},
        "controllers": [{"id": i, "name": c.name, "gains": c.name, "title": c.title}
                        for i, c in enumerate(controllers().values())],
        "references": [{"id": i, "name": r.name} for i, r in enumerate(REFERENCES.values())],
        "tick_functions": [
            {"name": f"{plant.prefix}ref_{r.name}_ticks", "base": f"{plant.prefix}ref_{r.name}",
             "kind": r.name, "tick": _vector_doc(TICK)} for r in tick_functions(specs)],
        "functions": [
            {"name": f"{plant.prefix}{s.name}", "args": list(s.args), "inputs": [
                {"name": k.name, "length": len(k.symbols), "symbols": [str(x) for x in k.symbols]}
                for k in s.arg_kinds()], "outputs": [n for n, _ in s.outputs]}
            for s in specs],
    }
    return json.dumps(data, indent=2, sort_keys=False) + "\n"
