"""maglev_sym: the nested-saturation maglev controller, derived, generated into C, verified.

Pipeline: parameters -> model -> flatness -> references/controllers -> codegen ->
build -> bindings -> simulation -> plots.

The public names are loaded on first use (PEP 562): ``import maglev_sym`` itself imports
neither SymPy nor CasADi, so the command line starts at once; ``maglev_sym.simulate``
imports the runtime.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time see __getattr__
    from .runtime.firmware_bindings import FirmwareController
    from .runtime.parameters import (
        BezierReference,
        NestedGains,
        PlantParams,
        SineReference,
        SlidingGains,
    )
    from .runtime.sensor import SensorModel
    from .runtime.simulation import SimulationResult, simulate
    from .spec.version import __version__
    from .symbolic.equilibrium import equilibrium_state

__all__ = ["simulate", "SimulationResult", "PlantParams", "NestedGains", "SlidingGains",
           "BezierReference", "SineReference", "equilibrium_state", "SensorModel",
           "FirmwareController", "__version__"]

#: public name -> the module that defines it
_HOME = {"simulate": ".runtime.simulation", "SimulationResult": ".runtime.simulation",
         "PlantParams": ".runtime.parameters", "NestedGains": ".runtime.parameters",
         "SlidingGains": ".runtime.parameters", "BezierReference": ".runtime.parameters",
         "SineReference": ".runtime.parameters",
         "equilibrium_state": ".symbolic.equilibrium", "__version__": ".spec.version",
         "SensorModel": ".runtime.sensor", "FirmwareController": ".runtime.firmware_bindings"}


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
