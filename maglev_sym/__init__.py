"""maglev_sym: the nested-saturation maglev controller, derived, generated into C, verified.

Pipeline: parameters -> model -> flatness -> references/controllers -> codegen ->
build -> bindings -> simulation -> plots.
"""

from .runtime.parameters import (
    BezierReference,
    NestedGains,
    PlantParams,
    SineReference,
    SlidingGains,
)
from .runtime.simulation import SimulationResult, simulate
from .spec.version import __version__
from .symbolic.equilibrium import equilibrium_state

__all__ = ["simulate", "SimulationResult", "PlantParams", "NestedGains", "SlidingGains",
           "BezierReference", "SineReference", "equilibrium_state", "__version__"]
