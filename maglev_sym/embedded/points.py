"""Argument values by kind: nominal parameters and the per-point kinds along a run.

The precision measurement and the processor-in-the-loop data evaluate *every* manifest
function on the same points; both build each function's inputs from its argument kinds
(``api.ApiFunction.args``) with the two maps below, so that no per-function table exists.
"""

from __future__ import annotations

import numpy as np

from ..codegen.kinds import arg_kinds
from ..controllers import get_controller
from ..references import REFERENCES
from ..runtime.parameters import plant_params_class
from . import api

__all__ = ["parameter_values", "trajectory_points", "inputs_of", "producer"]


def parameter_values(**overrides) -> dict[str, np.ndarray]:
    """``{kind: value}`` for every parameter kind (:func:`.api.parameter_kinds`).

    The plant's parameters (``PlantParams()``, also for ``plant_ctrl``), each controller's
    declared default gains, each reference's default parameters for this plant, and the
    header's nominal ``umax``; ``overrides`` replace any of them.
    """
    plant = api.plant()
    kinds = arg_kinds(plant)
    dflt = api.header_defaults()
    ctrl, refs = set(api.controller_kinds()), set(api.reference_kinds())
    out = {}
    for k in api.parameter_kinds():
        if k in ctrl:
            v = get_controller(k).gains.defaults
        elif k in refs:
            v = plant.default_reference(REFERENCES[k])
        elif kinds[k].vector is plant.params:  # plant, plant_ctrl
            v = plant_params_class(plant)().as_array()
        else:
            v = dflt[k]
        out[k] = np.array(v, dtype=float)
    for k, v in overrides.items():
        if k not in out:
            raise KeyError(f"{k} is not a parameter kind of the API ({sorted(out)})")
        out[k] = np.asarray(v, dtype=float).reshape(-1)
    return out


def producer(kind: str) -> api.ApiFunction:
    """The function that computes a per-point kind from others: the function whose
    outputs are that kind's symbols (``F`` <- the flat map)."""
    syms = None
    for f in api.manifest()["functions"]:
        for k, i in zip(f["args"], f["inputs"]):
            if k == kind:
                syms = tuple(i["symbols"])
    for f in api.functions():
        if f.outputs == syms:
            return f
    raise KeyError(f"no function computes the kind {kind!r}")


def reference_function(reference: str) -> api.ApiFunction:
    """The function evaluating a reference: arguments (``t``, the reference's kind)."""
    return next(f for f in api.functions() if f.args == ("t", reference))


def trajectory_points(res, reference: str, params: dict, ld) -> dict[str, np.ndarray]:
    """``{kind: (n, len) array}`` for every per-point kind along the logged run ``res``:
    the state ``x``, the input ``u``, the time ``t``, the derivatives ``ref`` of the run's
    reference, and the flat coordinates ``F`` computed by their producer (the flat map)."""
    t = np.asarray(res.t, dtype=float)
    R, _ = ld.batch(reference_function(reference).name, t[:, None], params[reference])
    base = {"x": np.asarray(res.x, dtype=float), "u": np.asarray(res.u, dtype=float)[:, None],
            "t": t[:, None], "ref": R}
    out = {}
    for k in api.per_point_kinds():
        if k in base:
            out[k] = base[k]
            continue
        if k.startswith("xa_"):  # a controller's (x, z): the logged state, z = 0
            nz = api.vector_kinds()[k]["length"] - base["x"].shape[1]
            out[k] = np.column_stack([base["x"], np.zeros((len(t), nz))])
            continue
        f = producer(k)
        out[k] = ld.batch(f.name, *inputs_of(f, base, params))[0]
    return out


def inputs_of(f: api.ApiFunction, points: dict, params: dict, n: int | None = None) -> list:
    """The inputs of ``f``: per-point kinds from ``points``; parameters from ``params``,
    tiled to ``n`` rows when ``n`` is given."""
    out = []
    for k in f.args:
        if k in points:
            out.append(points[k])
        elif n is None:
            out.append(params[k])
        else:
            out.append(np.tile(params[k], (n, 1)))
    return out


def limit_samples(vector, nominal, rng, n: int) -> np.ndarray:
    """``n`` values of a limit kind (``umax``, ``limits``): each element that may be +inf
    (a voltage limit) is +inf (``NO_LIMIT``) at half the points and in [1, 100] V at the
    others; the other elements keep their ``nominal`` values.

    Parameters
    ----------
    vector : Vector
        The kind's declared vector (its ``infinite`` fields are sampled).
    nominal : array_like
        The nominal value of the kind.
    rng : numpy.random.Generator
    n : int

    Returns
    -------
    numpy.ndarray
        ``(n, len(vector))``.
    """
    out = np.tile(np.asarray(nominal, dtype=float), (n, 1))
    for i, f in enumerate(vector.fields):
        if f.infinite:
            out[:, i] = np.where(rng.uniform(0, 1, n) < 0.5, np.inf, 10.0 ** rng.uniform(0, 2, n))
    return out
