"""The argument kinds of the generated API: what each C function takes.

Each argument has a *kind* (:class:`ArgKind`, made from a declared
:class:`~maglev_sym.spec.vectors.Vector`: the plant's parameters, a controller's gains, a
reference's parameters, the voltage limit, the runtime limits, a stateful controller's
augmented state) that fixes its length, its C size macro and its validator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import sympy as sp

from ..controllers import REF, controllers
from ..plants import default_plant
from ..references import REFERENCES, t
from ..spec.vectors import Field, Vector
from ..symbolic.flatness import derive

__all__ = ["ArgKind", "arg_kinds", "ctrl_plant_symbols", "U_MAX", "UMAX", "state_key",
           "state_vector", "LIMITS_KEY", "LEGACY_LENGTH", "limits_vector", "gap_unit",
           "current_field"]

U_MAX = sp.Symbol("u_max", real=True)
#: the voltage limit of the fused stages: a positive normal number, or +inf for none
#: (``<PREFIX>NO_LIMIT``); NaN, 0, negative and subnormal limits are invalid (ERR_PARAM)
UMAX = Vector("umax", "umax", "voltage limit |u| <= umax [V]; +inf (NO_LIMIT): no limit", [
    Field("u_max", 20.0, "V", "voltage limit |u| <= u_max; +inf: no limit", positive=True,
          symbol=U_MAX, infinite=True)])


def ctrl_plant_symbols(plant) -> tuple[sp.Symbol, ...]:
    """The controller's own copy of the plant parameters (a model that may differ)."""
    return tuple(sp.Symbol(f"{s.name}_c", positive=True) for s in plant.params.symbols)


def state_key(controller) -> str:
    """The argument kind of a controller's state: ``x``, or ``xa_<name>`` (the augmented
    state (x, z)) for a controller with internal states."""
    return f"xa_{controller.name}" if controller.states else "x"


def state_vector(plant, controller) -> Vector:
    """The augmented state (x, z) of a controller with internal states (z0 = 0)."""
    fields = list(plant.state) + [Field(z.name, 0.0, z.unit, z.doc, symbol=z.symbol)
                                  for z in controller.states]
    return Vector(state_key(controller), "xa", "augmented state (" + ", ".join(
        f"{f.name} [{f.unit}]" for f in fields) + f"): plant state and {controller.name}'s "
        "internal states", fields, validated=False)


#: the argument kind (and C argument name) of the limits
LIMITS_KEY = "limits"
#: the length of the vector before i_min was appended: a sequence of this length (the
#: pre-existing Python form) is completed with the defaults of the later fields (i_min = 0)
LEGACY_LENGTH = 3


def gap_unit(plant) -> str:
    """The unit of the plant's gap: the state's unit when the gap is a state, else ``1``
    (the beam balance's gap sin x1 is a number)."""
    for f in plant.state:
        if sp.sympify(plant.gap) == f.symbol:
            return f.unit
    return "1"


def current_field(plant):
    """The plant's state field of the coil current (``plant.current_index``)."""
    return plant.state[plant.current_index]


@cache
def limits_vector(plant) -> Vector:
    """The declared limits of ``plant``'s API: (gap_min, p_min, u_max, i_min), defaults
    the plant's thresholds, no voltage limit and no current bound (i_min = 0)."""
    gth, pth = plant.gap_threshold, plant.p_threshold
    p_unit = f"{plant.flat_units[0]}/({plant.input.unit} s^{plant.n})" if plant.flat_units \
        else "1"
    cur = current_field(plant)
    return Vector(LIMITS_KEY, LIMITS_KEY,
                  f"physical limits (gap_min [{gap_unit(plant)}], p_min [{p_unit}], u_max "
                  f"[V], i_min [{cur.unit}]; u_max = +inf (NO_LIMIT): no voltage limit; "
                  "i_min = 0: no current bound)", [
                      Field("gap_min", gth.value, gap_unit(plant),
                            f"{gth.doc} (default {plant.macro_prefix}{gth.name}); |gap| below "
                            "it: ERR_SINGULAR", positive=True,
                            symbol=sp.Symbol("gap_min", positive=True)),
                      Field("p_min", pth.value, p_unit,
                            f"{pth.doc} (default {plant.macro_prefix}{pth.name}); below it: "
                            "ERR_LOW_GAIN", positive=True,
                            symbol=sp.Symbol("p_min", positive=True)),
                      Field("u_max", math.inf, "V",
                            "voltage limit |u| <= u_max; +inf (NO_LIMIT): no limit",
                            positive=True, symbol=U_MAX, infinite=True),
                      # appended last: indices 0-2 keep their meaning
                      Field("i_min", 0.0, cur.unit,
                            f"smallest accepted |{cur.name}| ({cur.doc}); below it: "
                            "ERR_LOW_GAIN; 0: no bound", nonnegative=True,
                            symbol=sp.Symbol("i_min", nonnegative=True))])


@dataclass(frozen=True, eq=False)
class ArgKind:
    """A runtime input vector of the C API: its C name, symbols, doc, size macro, validator."""

    key: str
    name: str
    symbols: tuple
    doc: str
    size_macro: str
    vector: Vector | None = None
    check: str | None = None  # C validator suffix (``valid_<check>``), or None

    def __len__(self) -> int:
        return len(self.symbols)


@cache
def arg_kinds(plant=None) -> dict[str, ArgKind]:
    """Every argument kind of ``plant``'s API, by key (``x``, ``plant``, ``nested``...)."""
    plant = plant or default_plant()
    d = derive(plant)
    mp = plant.macro_prefix
    xv = plant.state_vector()

    def kind(key, vec, name=None, macro=None, doc=None, symbols=None):
        return ArgKind(key, name or vec.c_arg, tuple(symbols or vec.symbols), doc or vec.doc,
                       macro or f"{mp}N{vec.name.upper()}", vec,
                       vec.name if vec.validated else None)

    flat_doc = "flat coordinates (" + ", ".join(
        f"F{i + 1} [{u}]" for i, u in enumerate(plant.flat_units)) + ")"
    kinds = {
        "x": ArgKind("x", "x", plant.state_symbols, xv.doc, f"{mp}NX", xv),
        "u": ArgKind("u", "u", (plant.u,), f"{plant.input.doc} {plant.input.symbol} "
                     f"[{plant.input.unit}]", f"{mp}NU"),
        "F": ArgKind("F", "F", tuple(d.FLAT), flat_doc, f"{mp}NX"),
        "t": ArgKind("t", "t", (t,), "time t [s]", f"{mp}NT"),
        "ref": ArgKind("ref", "ref", tuple(REF[:plant.n + 1]),
                       "reference derivatives (y*, y*', y*'', y*''')", f"{mp}NREF"),
        "plant": kind("plant", plant.params),
        "plant_ctrl": kind("plant_ctrl", plant.params, name="plant_ctrl",
                           symbols=ctrl_plant_symbols(plant),
                           doc=plant.params.doc.replace("plant parameters",
                                                        "plant parameters the controller uses")),
        "umax": kind("umax", UMAX, macro=f"{mp}NU"),
    }
    kinds[LIMITS_KEY] = kind(LIMITS_KEY, limits_vector(plant))
    for ref in REFERENCES.values():
        kinds[ref.name] = kind(ref.name, ref.vector)
    for c in controllers().values():
        kinds[c.name] = kind(c.name, c.gains)
        if c.states:
            key = state_key(c)
            kinds[key] = kind(key, state_vector(plant, c), macro=f"{mp}NXA_{c.name.upper()}")
    return kinds


