"""maglev_sym: the nested-saturation maglev controller, derived, generated into C, verified.

Pipeline: parameters -> model -> flatness -> references/controllers -> codegen ->
build -> bindings -> simulation -> plots.
"""

from .operating_point import equilibrium_state
from .parameters import BezierReference, NestedGains, PlantParams, SineReference, SlidingGains
from .simulation import SimulationResult, simulate

__version__ = "0.1.0"
__all__ = ["simulate", "SimulationResult", "PlantParams", "NestedGains", "SlidingGains",
           "BezierReference", "SineReference", "equilibrium_state", "__version__"]
