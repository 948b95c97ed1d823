"""The point sets of the float-versus-double comparison (:mod:`.precision`).

* admissible random sets, built argument kind by argument kind from the manifest and
  the declarations (:func:`admissible_sets`, :data:`SETS`);
* the paper's closed-loop trajectories, every manifest function evaluated along them
  (:func:`trajectory_sets`).
"""

from __future__ import annotations

import numpy as np

from ..codegen.kinds import arg_kinds
from ..controllers import get_controller
from ..references import REFERENCES
from ..runtime.bindings import load_library
from ..runtime.simulation import simulate
from ..studies.experiments import PAPER_X0, T_BEZIER, T_SINE
from ..symbolic.equilibrium import equilibrium_current
from . import api, points, realisable
from .precision import kernels, libraries, running_error

__all__ = ["PLANT_SPREAD", "GAIN_SPREAD", "REF_SPREAD", "TRAJECTORY_UMAX", "random_references",
           "inputs_for", "SETS", "depends_on_state", "admissible_sets", "closed_loop_runs",
           "trajectory_inputs", "trajectory_sets"]

# ---------------------------------------------------------------- admissible point sets
#
# Every function's inputs are built argument kind by argument kind (the manifest's
# "args"): no table of functions.  Parameter vectors come from their declarations
# (defaults and Vector.sample), the flat coordinates from the flat map.

#: spread of Vector.sample for the plant's parameters and for the gains ('general')
PLANT_SPREAD = 0.35
GAIN_SPREAD = 0.8
#: spread of Vector.sample for the reference parameters (every set)
REF_SPREAD = 0.5
#: the voltage limit on the closed-loop trajectories (stage functions, second copy)
TRAJECTORY_UMAX = 30.0


def _signed(rng, n, lo, hi):
    return rng.choice([-1.0, 1.0], n) * rng.uniform(lo, hi, n)


def _states(rng, n, near_singular=False):
    if near_singular:
        s = 10.0 ** rng.uniform(-5, -3, n)
        base = rng.choice([0.0, np.pi, -np.pi], n)
        x1 = np.where(base == 0.0, rng.choice([-1.0, 1.0], n) * np.arcsin(s),
                      base - np.sign(base) * np.arcsin(s))
        x3 = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-6, -2, n)
        return np.stack([x1, rng.uniform(-3, 3, n), x3], axis=1)
    return np.stack([_signed(rng, n, 0.05, 1.4), rng.uniform(-3, 3, n),
                     _signed(rng, n, 0.05, 10.0)], axis=1)


def random_references(rng, n):
    """``n`` random reference derivatives (x1*, x1*', x1*'', x1*''') of the sets."""
    return np.stack([_signed(rng, n, 0.05, 1.4), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n),
                     rng.uniform(-10, 10, n)], axis=1)


def _float_admissible(vec, rng, n, spread):
    """``n`` points of ``vec.sample`` that stay admissible for the double check once rounded
    to float (both variants see the rounded values)."""
    out = np.empty((0, len(vec)))
    while len(out) < n:
        g32 = vec.sample(rng, 2 * n, spread).astype(np.float32).astype(float)
        out = np.vstack([out, g32[vec.admissible(g32)]])
    return out[:n]


def _times(rng, n, vec, refp):
    """Times over a reference's transition: its fields in seconds span [-1, 1.1 max] (plus
    U(-1, 1)); a reference without such fields is sampled over [0, 100] s."""
    cols = [i for i, f in enumerate(vec.fields) if f.unit == "s"]
    if not cols:
        return rng.uniform(0, 100, (n, 1))
    tmax = np.max(refp[:, cols], axis=1)
    return (rng.uniform(-1, 1, n) + rng.uniform(0, 1.1, n) * tmax)[:, None]


def inputs_for(name, rng, n, general, near_singular):
    """Random admissible inputs of ``name``, kind by kind (``general``: sampled plants and
    gains; ``near_singular``: states near the singular set)."""
    plant = api.plant()
    kinds = arg_kinds(plant)
    f = api.function(name)
    nominal = points.parameter_values()
    ctrl, refs = set(api.controller_kinds()), set(api.reference_kinds())
    v: dict = {}
    for k in f.args:  # parameters first: the per-point kinds may depend on them
        if kinds[k].vector is plant.params:
            v[k] = (plant.params.sample(rng, n, PLANT_SPREAD) if general
                    else np.tile(nominal[k], (n, 1)))
        elif k in ctrl:
            v[k] = (_float_admissible(get_controller(k).gains, rng, n, GAIN_SPREAD) if general
                    else np.tile(nominal[k], (n, 1)))
        elif k in refs:
            v[k] = REFERENCES[k].vector.sample(rng, n, REF_SPREAD)
        elif not getattr(kinds[k].vector, "finite_required", True):  # umax, limits
            v[k] = points.limit_samples(kinds[k].vector, nominal[k], rng, n)
    x = _states(rng, n, near_singular)
    for k in f.args:
        if k == "x":
            v[k] = x
        elif k.startswith("xa_"):  # a controller's (x, z): the state, then z
            nz = api.vector_kinds()[k]["length"] - x.shape[1]
            v[k] = np.column_stack([x, rng.normal(0.0, 0.1, (n, nz))])
        elif k == "u":
            v[k] = rng.uniform(-50, 50, (n, 1))
        elif k == "ref":
            v[k] = random_references(rng, n)
        elif k == "t":
            r = next(a for a in f.args if a in refs)
            v[k] = _times(rng, n, REFERENCES[r].vector, v[r])
        elif k not in v:  # computed from others: the flat coordinates of x
            prod = points.producer(k)
            pk = next(a for a in prod.args if kinds[a].vector is plant.params)
            src = {"x": x, pk: v.get(pk, np.tile(nominal[pk], (n, 1)))}
            v[k] = load_library().batch(prod.name, *[src[a] for a in prod.args],
                                        check=False)[0]
    if "ref" in f.args:  # only references at which the algorithm is real (realisable.py)
        realisable.redraw(lambda: running_error(kernels()[name], [v[a] for a in f.args], True)[0],
                          v["ref"], lambda m: random_references(rng, m))
    return [v[k] for k in f.args]


#: name -> (general plants/gains, near-singular states, description)
SETS = {
    "paper": (False, False, "paper's plant and gains (the declared defaults); |x1| in "
              "[0.05, 1.4] rad, x2 in [-3, 3] rad/s, |x3| in [0.05, 10] A, |x1*| in [0.05, 1.4], "
              "x1*' in [-1, 1], x1*'' in [-3, 3], x1*''' in [-10, 10]; the reference "
              f"parameters drawn by `Vector.sample` (spread {REF_SPREAD}) around the declared "
              "defaults (times: U(-1, 1) + U(0, 1.1) max(t_i, t_f) for the Bezier reference, "
              "U(0, 100) s for the sine)"),
    "general": (True, False, "as 'paper', with the plant's parameters and every controller's "
                "gains drawn by `Vector.sample` (log-normal around the declared defaults, "
                f"spread {PLANT_SPREAD} and {GAIN_SPREAD}; gains kept only if admissible after "
                "rounding to float)"),
    "near_singular": (True, True, "as 'general' but |sin x1| in [1e-5, 1e-3] (near 0 and +-pi) "
                      "and |x3| in [1e-6, 1e-2] A"),
}


def depends_on_state(name) -> bool:
    """The function takes the state or the flat coordinates (not a reference alone)."""
    return any(k in ("x", "F") or k.startswith("xa_") for k in api.function(name).args)


def admissible_sets(n: int = 20000, seed: int = 20261213):
    """``{(function, set): inputs}`` of random admissible points (seeded); the
    near-singular set only for functions of the state (not the references)."""
    out = {}
    for j, (set_name, (general, near, _)) in enumerate(SETS.items()):
        for i, name in enumerate(api.function_names()):
            if near and not depends_on_state(name):
                continue
            rng = np.random.default_rng([seed, j, i])
            out[(name, set_name)] = inputs_for(name, rng, n, general, near)
    return out


# ---------------------------------------------------------------- closed-loop trajectories

def closed_loop_runs():
    """The paper's closed-loop scenarios (Section 4, as in ``experiments.run_demo``)."""

    x0_wp = (-0.1, 0.0, equilibrium_current(-0.1))
    x0_04 = (0.4, 0.0, equilibrium_current(0.4))
    runs = {
        "nested sine, x0 = (0.4, 0, i_eq)": ("nested", "sine", x0_04, T_SINE),
        "nested sine, paper x0": ("nested", "sine", PAPER_X0, T_SINE),
        "nested sine, x0 = (-0.1, 0, i_eq)": ("nested", "sine", x0_wp, T_SINE),
        "nested bezier, paper x0": ("nested", "bezier", PAPER_X0, T_BEZIER),
        "nested bezier, x0 = (-0.1, 0, i_eq)": ("nested", "bezier", x0_wp, T_BEZIER),
        "sliding sine, paper x0": ("sliding", "sine", PAPER_X0, T_SINE),
        "sliding sine, x0 = (-0.1, 0, i_eq)": ("sliding", "sine", x0_wp, T_SINE),
        "sliding bezier, paper x0": ("sliding", "bezier", PAPER_X0, T_BEZIER),
    }
    return {k: (v, simulate(v[0], v[1], v[2], t_final=v[3])) for k, v in runs.items()}


def trajectory_inputs(controller: str, reference: str, res):
    """``{function: inputs}``: every manifest function on the logged trajectory ``res``
    (those of another reference left out), parameters at their declared defaults (the
    values ``simulate`` used); functions with a limit ``umax`` twice, without one and with
    :data:`TRAJECTORY_UMAX`."""
    ld, _ = libraries()
    n = len(res.t)
    params = points.parameter_values()
    pts = points.trajectory_points(res, reference, params, ld)
    other_refs = set(api.reference_kinds()) - {reference}
    out = {}
    for f in api.functions():
        if other_refs & set(f.args):
            continue
        inputs = points.inputs_of(f, pts, params, n)
        if "umax" in f.args:
            i = f.arg("umax")
            inputs = [np.vstack([a, a]) for a in inputs]
            inputs[i] = np.repeat([[np.inf], [TRAJECTORY_UMAX]], n, axis=0)  # none, then 30 V
        out[f.name] = inputs
    return out


def trajectory_sets():
    """``{(function, run label): inputs}`` over the closed-loop runs, and the runs."""
    runs = closed_loop_runs()
    out = {}
    for label, ((ctrl, ref, _, _), res) in runs.items():
        for name, inputs in trajectory_inputs(ctrl, ref, res).items():
            out[(name, label)] = inputs
    return out, runs
