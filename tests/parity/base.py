"""One valid point of every function of a plant, from the declarations: the nominal state
(and z = 0), a reference that is the flat image of a nearby state, the plant's default
parameters, gains, reference parameters and limits."""

from __future__ import annotations

import numpy as np

from maglev_sym.codegen.kinds import arg_kinds
from maglev_sym.controllers import controllers, default_gains
from maglev_sym.references import REFERENCES

from .formulas import formulas

__all__ = ["base_args", "nominal_state"]


def nominal_state(plant) -> np.ndarray:
    return np.array([f.default for f in plant.state], dtype=float)


def base_args(plant, keys) -> list[np.ndarray]:
    """A single valid point of a function taking the argument kinds ``keys``, in order."""
    form = formulas(plant)
    kinds = arg_kinds(plant)
    x0 = nominal_state(plant)
    P0 = plant.params.defaults
    near = x0 * np.r_[0.95, np.ones(plant.n - 1)]
    near[1:-1] = 0.0
    ref = np.r_[form.flat(near[None], P0[None])[0], 0.0]
    out = []
    for key in keys:
        if key == "x":
            out.append(x0)
        elif key.startswith("xa_"):
            out.append(np.r_[x0, np.zeros(len(kinds[key]) - plant.n)])
        elif key in ("plant", "plant_ctrl"):
            out.append(P0.copy())
        elif key == "ref":
            out.append(ref.copy())
        elif key == "u":
            out.append(np.array([plant.input.default]))
        elif key == "F":
            out.append(form.flat(x0[None], P0[None])[0])
        elif key == "t":
            out.append(np.array([1.0]))
        elif key in REFERENCES:
            out.append(np.array(plant.default_reference(REFERENCES[key]), dtype=float))
        elif key in controllers():
            out.append(default_gains(key, plant).as_array())
        else:  # umax, limits: the declared defaults (u_max = 20 V, limits with none)
            out.append(kinds[key].vector.defaults)
    return out
