"""Controller registry: one module per controller, each defining ``CONTROLLER``.

Modules of this package are discovered by name; the registry is sorted by the
declared ``order`` then the name, and a controller's C id is its position.  To add a
controller, add a module with a ``CONTROLLER`` declaration (see ``sliding.py``) and
run ``make codegen``: code generation, the simulator, ``simulate``, the CLI, sweeps,
the Python twin and the harnesses pick it up.
"""

from __future__ import annotations

from functools import cache

from ..plants import get_plant
from ..spec.registry import discover
from .base import REF, ControlLaw, Controller, sat, tracking_errors

__all__ = ["Controller", "ControlLaw", "controllers", "get_controller", "controller_id", "default_gains",
           "REF", "sat", "tracking_errors"]


@cache
def controllers() -> dict[str, Controller]:
    """Every declared controller, by name, in C id order."""
    found = discover(__name__, __path__, "CONTROLLER", Controller)
    return dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))


def get_controller(name: str | Controller) -> Controller:
    """The controller registered as ``name``; ValueError lists the choices."""
    if isinstance(name, Controller):
        return name
    reg = controllers()
    if not isinstance(name, str) or name not in reg:
        raise ValueError(f"controller must be one of {list(reg)}, got {name!r}")
    return reg[name]


def default_gains(controller: str | Controller, plant=None):
    """Default gains of ``controller`` (a Controller or its name) for ``plant``.

    Parameters
    ----------
    controller : str or Controller
    plant : Plant or str, optional
        Default: the beam balance.

    Returns
    -------
    VectorValue
        The plant's ``gain_defaults`` entry for the controller if it has one, else the
        controller's declared defaults (the paper's, for the beam balance).
    """
    return get_controller(controller).gains_for(get_plant(plant))


def controller_id(name: str) -> int:
    """C id of a controller (``MAGLEV_CTRL_<NAME>``): its position in the registry."""
    return list(controllers()).index(get_controller(name).name)
