"""Controller registry: one module per controller, each defining ``CONTROLLER``.

Modules of this package are discovered by name; the registry is sorted by the
declared ``order`` then the name, and a controller's C id is its position.  To add a
controller, add a module with a ``CONTROLLER`` declaration (see ``sliding.py``) and
run ``make codegen``: code generation, the simulator, ``simulate``, the CLI, sweeps,
the Python twin and the harnesses pick it up.

The module-level functions below are the paper's two controllers on the beam-balance
plant, kept for the paper check and the tests.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..spec.registry import discover
from .base import REF, ControlLaw, Controller, sat, tracking_errors

__all__ = ["Controller", "ControlLaw", "controllers", "get_controller", "controller_id", "REF",
           "sat", "tracking_errors", "NESTED_GAIN_SYMBOLS", "SLIDING_GAIN_SYMBOLS", "T_MATRIX",
           "nested_saturation", "sliding_mode", "lyapunov_nested", "sliding_surface",
           "closed_loop_flat_derivative", "scaled_coordinates", "nested_virtual_input", "h_p"]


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


def controller_id(name: str) -> int:
    """C id of a controller (``MAGLEV_CTRL_<NAME>``): its position in the registry."""
    return list(controllers()).index(get_controller(name).name)


# ------------------------------------------------------------------ the paper's controllers
from . import nested as _nested_mod  # noqa: E402
from . import sliding as _sliding_mod  # noqa: E402

NESTED_GAIN_SYMBOLS = _nested_mod.GAINS.symbols
SLIDING_GAIN_SYMBOLS = _sliding_mod.GAINS.symbols
T_MATRIX = _nested_mod.T_MATRIX
nested_virtual_input = _nested_mod.virtual_input


def _beam():
    from ..plants import default_plant

    return default_plant().derivation()


def h_p(form: str = "derived", derivation=None) -> tuple[sp.Expr, sp.Expr]:
    """h, p in state form: derived, or the paper's printed (7) (comparison only)."""
    d = derivation or _beam()
    if form == "derived":
        return d.h_state, d.p_state
    if form == "printed":
        from ..paper.printed import printed_h_p_state

        return printed_h_p_state(d.flat_map)
    raise ValueError(f"form must be 'derived' or 'printed', got {form!r}")


def scaled_coordinates(e: sp.Matrix | None = None) -> sp.Matrix:
    """q~ = T diag(1, 1/omega, 1/omega^2) e (default e: the beam's tracking errors)."""
    return _nested_mod.scaled_coordinates(tracking_errors(_beam()) if e is None else e)


def closed_loop_flat_derivative(u_expr: sp.Expr) -> sp.Matrix:
    """dF/dt along the beam-balance plant with input ``u_expr`` (unsimplified)."""
    return _beam().closed_loop_flat_derivative(u_expr)


def _law(name: str, form: str) -> ControlLaw:
    d = _beam()
    h, p = h_p(form, d)
    return get_controller(name).derive(d, h, p)


def nested_saturation(form: str = "derived") -> dict[str, sp.Expr]:
    """Nested-saturation law on the beam: ``u``, ``v``, ``q``, ``h``, ``p``."""
    c = _law("nested", form)
    return {"u": c.u, "p": c.p, **c.parts}


def sliding_mode(form: str = "derived") -> dict[str, sp.Expr]:
    """Sliding-mode law (33) on the beam: ``u``, ``sigma``, ``h``, ``p``."""
    c = _law("sliding", form)
    return {"u": c.u, "p": c.p, **c.parts}


def lyapunov_nested(form: str = "derived") -> dict[str, sp.Expr]:
    """V1, V2, V3, V and their derivatives along the beam's closed loop."""
    return _nested_mod.lyapunov(_beam(), _law("nested", form))


def sliding_surface(form: str = "derived") -> dict[str, sp.Expr]:
    """sigma of (33) and its time derivative along the beam's closed loop."""
    return _sliding_mod.sliding_surface(_beam(), _law("sliding", form))
