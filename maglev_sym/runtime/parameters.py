"""Runtime parameter objects: frozen dataclasses generated from the declarations.

Each class here is made from one :class:`~maglev_sym.spec.vectors.Vector` (the plant's
parameters in :mod:`maglev_sym.plants.beam_balance`, each controller's gains in its
module of :mod:`maglev_sym.controllers`, each reference's parameters in
:mod:`maglev_sym.references`): the fields, their order (the C index), defaults, units
and the checks all come from there.  Invalid values raise :class:`ValueError` naming
the field and the reason.
"""

from __future__ import annotations

from ..controllers import get_controller
from ..plants import default_plant
from ..references import REFERENCES
from ..spec.values import make_dataclass

__all__ = ["PlantParams", "NestedGains", "SlidingGains", "BezierReference", "SineReference",
           "PAPER_PLANT", "PAPER_NESTED", "PAPER_SLIDING", "plant_params_class"]


def _plant_namespace(plant):
    consts = plant.derived_constants

    def make_property(name, expr):
        import sympy as sp

        fn = sp.lambdify([plant.params.symbols], expr, modules="math")

        def prop(self):
            return fn(list(self.as_array()))

        prop.__doc__ = f"{name} = {expr} (derived from the parameters)."
        return property(prop)

    def perturbed(self, **relative: float):
        """Return a copy with ``name = value * (1 + relative[name])``."""
        unknown = set(relative) - set(self.field_names())
        if unknown:
            raise ValueError(f"unknown plant parameter(s) {sorted(unknown)}")
        values = {n: getattr(self, n) * (1.0 + relative.get(n, 0.0)) for n in self.field_names()}
        return type(self)(**values)

    ns = {name: make_property(name, expr) for name, expr in consts.items()}
    ns["perturbed"] = perturbed
    ns["PLANT"] = plant
    return ns


def plant_params_class(plant, cls_name: str | None = None) -> type:
    """The parameter dataclass of ``plant``."""
    cls = plant.__dict__.get("_params_class")
    if cls is None:
        name = cls_name or "".join(w.title() for w in plant.name.split("_")) + "Params"
        cls = make_dataclass(
            plant.params, name, f"Physical parameters of the {plant.title}, SI units.",
            namespace=_plant_namespace(plant), module=__name__)
        object.__setattr__(plant, "_params_class", cls)
    return cls


PlantParams = plant_params_class(default_plant(), "PlantParams")
NestedGains = get_controller("nested").gains_dataclass
SlidingGains = get_controller("sliding").gains_dataclass
BezierReference = REFERENCES["bezier"].dataclass
SineReference = REFERENCES["sine"].dataclass

PAPER_PLANT = PlantParams()
PAPER_NESTED = NestedGains()
PAPER_SLIDING = SlidingGains()
