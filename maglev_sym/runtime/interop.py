"""Interoperability with pandas/xarray, python-control and CasADi.

* :func:`to_pandas`, :func:`to_xarray`: a :class:`~maglev_sym.runtime.simulation.SimulationResult`
  as a table (one row per logged step, columns named after the plant's declaration).
* :func:`plant_nlsys`, :func:`controller_nlsys`: ``control.NonlinearIOSystem`` objects
  whose right-hand side and output are the generated C (through
  :mod:`maglev_sym.runtime.bindings`), to be connected with ``control.interconnect`` and
  simulated with ``control.input_output_response``.
* :func:`casadi_function`: the derivation of one generated function as a
  ``casadi.Function`` (SX, differentiable, with named inputs and a column output), cached
  on disk (:mod:`maglev_sym.runtime.casadi_functions`).

pandas, xarray and python-control are optional: each function imports its library
when called and raises an ImportError that says what to install.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from ..codegen.casadi_abi import casadi_name
from ..controllers import controllers, default_gains, get_controller
from ..plants import default_plant, get_plant
from ..references import REFERENCES, get_reference
from .bindings import load_library
from .casadi_functions import casadi_function
from .frames import require, to_pandas, to_xarray
from .parameters import PlantParams, plant_params_class

__all__ = ["to_pandas", "to_xarray", "plant_nlsys", "controller_nlsys", "casadi_function",
           "casadi_external_name"]


# ---------------------------------------------------------------- python-control
def _as_vector(value, cls, default, what: str) -> np.ndarray:
    """``value`` (None, an instance of ``cls``, a mapping of its field names to values over
    ``default``, or a sequence) as a checked float64 vector."""
    if value is None:
        value = default
    if isinstance(value, Mapping):
        value = _replace(default, value, what)
    if not isinstance(value, cls):
        arr = np.asarray(value, dtype=float).reshape(-1)
        n = len(cls.field_names())
        if arr.size != n:
            raise ValueError(f"{what} must be a {cls.__name__} or {n} numbers "
                             f"({', '.join(cls.field_names())}), got {arr.size}")
        value = cls(*arr.tolist())  # the dataclass checks finiteness and the constraints
    return np.ascontiguousarray(value.as_array(), dtype=np.float64)


def _replace(default, values: Mapping, what: str):
    """``default`` (a parameter dataclass) with the fields named in ``values`` replaced."""
    names = type(default).field_names()
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"{what}: unknown parameter name(s) {unknown}; "
                         f"the names are {list(names)}")
    try:
        numbers = {k: float(v) for k, v in values.items()}
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what}: parameter values must be numbers ({err})") from None
    return dataclasses.replace(default, **numbers)  # the dataclass checks the values


def _known_names(plant) -> set[str]:
    """Every parameter name a system of this module may be given by python-control: the
    plant's, every controller's gains and every reference's parameters (an interconnected
    system passes its whole ``params`` dict to each of its subsystems)."""
    names = set(_plant_params_class(plant).field_names())
    for c in controllers().values():
        names.update(c.gains_dataclass.field_names())
    for r in REFERENCES.values():
        names.update(r.dataclass.field_names())
    return names


def _run_params(groups, known: set[str], what: str):
    """``apply(params)``: the vectors of ``groups`` ((dataclass instance, ...)) with the
    values python-control passes at run time (``params``) for their field names; a name
    that no system of this module knows is refused with a ValueError naming it."""
    memo = {}
    base = tuple(np.ascontiguousarray(g.as_array(), dtype=np.float64) for g in groups)

    def apply(params):
        if not params:
            return base
        key = tuple(sorted((k, repr(v)) for k, v in params.items()))  # values may be lists
        if key not in memo:
            unknown = sorted(set(params) - known)
            if unknown:
                raise ValueError(f"{what}: unknown parameter name(s) {unknown} (known: "
                                 f"{sorted(known)})")
            memo[key] = tuple(_as_vector({k: v for k, v in params.items()
                                          if k in type(g).field_names()}, type(g), g, what)
                              for g in groups)
        return memo[key]

    return apply


def _plant_params_class(plant):
    return PlantParams if plant is default_plant() else plant_params_class(plant)


def plant_nlsys(params=None, plant=None, *, name: str | None = None):
    """The plant as a ``control.NonlinearIOSystem`` backed by the generated C.

    The state derivative is ``maglev_plant_rhs(x, u, params)`` (``lib.call``), so a
    nonzero C status -- e.g. a state on the singular set ``sin x1 = 0`` -- raises
    :class:`~maglev_sym.runtime.bindings.MaglevStatusError` (a ``ValueError`` naming the C
    function and its status) instead of returning NaN.

    Parameters
    ----------
    params : PlantParams, mapping or sequence of float, optional
        Plant parameters (default: the plant's, the paper's for the beam balance); a
        mapping replaces the named ones (``{"m": 0.7}``).  python-control's run-time
        ``params`` (``input_output_response(..., params={"m": 0.7})``, also through an
        interconnection) replace them too, by name, for that run.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    name : str, optional
        System name (default: the plant's name).

    Returns
    -------
    control.NonlinearIOSystem
        States and outputs named after the plant's state (``x1``, ``x2``, ``x3``;
        output = state), one input named after the plant's input (``u``).

    Raises
    ------
    ImportError
        If python-control is not installed.
    ValueError
        If ``params`` is invalid or names an unknown parameter; at run time, if
        python-control's ``params`` holds a name that is neither a parameter of the plant
        nor a gain or a reference parameter of a controller system (which an
        interconnection passes the same dict to).
    """
    control = require("control", "plant_nlsys", "control")

    p = get_plant(plant)
    pcls = _plant_params_class(p)
    pv = _as_vector(params, pcls, pcls(), "params")
    at_run = _run_params([pcls(*pv)], _known_names(p), "plant_nlsys")
    lib = load_library(plant=p)
    states = [f.name for f in p.state]

    def updfcn(t, x, u, run_params):
        return lib.call("plant_rhs", x, u, at_run(run_params)[0])

    return control.nlsys(updfcn, None, inputs=[p.input.name], outputs=list(states),
                         states=list(states), name=name or p.name)


def controller_nlsys(controller: str = "nested", reference: str = "sine", gains=None,
                     reference_params=None, params=None, plant=None, *,
                     name: str | None = None, interconnect_seed: bool = True):
    """A controller and its reference as a static ``control.NonlinearIOSystem``.

    Output at time ``t`` and measured state ``x``:
    ``u = maglev_<controller>(x, maglev_ref_<reference>(t, reference_params), params,
    gains)``, both through ``lib.call``; a nonzero C status (singular state, current
    too small for the linearizing input...) raises
    :class:`~maglev_sym.runtime.bindings.MaglevStatusError` (a ``ValueError``).

    Parameters
    ----------
    controller : str
        A registered controller (``"nested"``, ``"sliding"``, ...).
    reference : str
        A registered reference (``"sine"``, ``"bezier"``).
    gains : the controller's gain dataclass or sequence of float, optional
        Default: the plant's default gains for this controller (the paper's).
    reference_params : the reference's dataclass or sequence of float, optional
        Default: the plant's default reference parameters.
    params : PlantParams, mapping or sequence of float, optional
        Plant parameters the controller uses (its model; default: the plant's).  ``gains``,
        ``reference_params`` and ``params`` may each be a mapping that replaces the named
        fields.  python-control's run-time ``params`` replace, by name, the model's plant
        parameters, the gains and the reference's parameters (the names are disjoint);
        a name unknown to every system of this module raises ValueError.
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    name : str, optional
        System name (default: the controller's name).
    interconnect_seed : bool
        At an input that is exactly all zeros where the C call fails, return 0
        instead of raising (default True).  ``control.interconnect`` evaluates every
        subsystem once with its internal inputs at their seed value 0, before the
        plant's outputs have propagated, and discards that value (python-control
        issue #1009; NaN would not do: the interconnection's matrix product spreads
        it to every signal).  This cannot hide a failure of a closed loop: it is only
        enabled where x = 0 is on the plant's singular set (its gap vanishes there,
        checked when the system is built), so ``maglev_plant_rhs`` raises if the state
        really is 0.  False: raise at every failing point, zero included.

    Returns
    -------
    control.NonlinearIOSystem
        No states; inputs named after the plant's state (the measured state), one
        output named after the plant's input, so that ``control.interconnect``
        connects it to :func:`plant_nlsys` by name.

    Raises
    ------
    ImportError
        If python-control is not installed.
    ValueError
        If a name or a parameter vector is invalid.
    """
    control = require("control", "controller_nlsys", "control")

    p = get_plant(plant)
    ctrl, ref = get_controller(controller), get_reference(reference)
    pcls = _plant_params_class(p)
    pv = _as_vector(params, pcls, pcls(), "params")
    gv = _as_vector(gains, ctrl.gains_dataclass, default_gains(ctrl, p), "gains")
    rcls = ref.dataclass
    rv = _as_vector(reference_params, rcls, rcls(*p.default_reference(ref)), "reference_params")
    groups = [pcls(*pv), ctrl.gains_dataclass(*gv), rcls(*rv)]
    at_run = _run_params(groups, _known_names(p), "controller_nlsys")
    lib = load_library(plant=p)
    ref_fn, ctrl_fn = f"ref_{ref.name}", ctrl.name

    # the all-zero input is python-control's seed (see ``interconnect_seed``); answering
    # it with 0 is safe only where the plant itself refuses x = 0 (gap(0) = 0)
    seed_ok = interconnect_seed and _gap_vanishes_at_zero(p)

    def outfcn(t, _x, y, run_params):
        pv, gv, rv = at_run(run_params)
        r = lib.call(ref_fn, [t], rv)
        if seed_ok and not np.any(y):
            status, u = lib.call_status(ctrl_fn, y, r, pv, gv)
            return u if status == 0 else np.zeros(1)
        return lib.call(ctrl_fn, y, r, pv, gv)

    return control.nlsys(None, outfcn, inputs=[f.name for f in p.state],
                         outputs=[p.input.name], name=name or ctrl.name)


def _gap_vanishes_at_zero(plant) -> bool:
    import sympy as sp

    gap0 = plant.gap.subs({s: 0 for s in plant.state_symbols})
    return sp.simplify(gap0) == 0


# ---------------------------------------------------------------- CasADi
def casadi_external_name(name: str, plant=None) -> str:
    """The name to pass to ``casadi.external`` for generated function ``name``.

    ``casadi_external_name("nested")`` is ``"maglev_casadi_nested"``: the library's
    ``maglev_nested`` has the C API's signature, so its CasADi ABI lives under
    another name (see :mod:`maglev_sym.codegen.casadi_abi`).

    Parameters
    ----------
    name : str
        A generated function without the plant prefix.
    plant : str or Plant, optional

    Returns
    -------
    str
    """
    return casadi_name(name, plant)
