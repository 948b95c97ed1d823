"""maglev_sym: the nested-saturation maglev controller, derived, generated into C, verified.

Pipeline: parameters -> model -> flatness -> references/controllers -> codegen ->
build -> bindings -> simulation -> plots.
"""

__version__ = "0.1.0"
