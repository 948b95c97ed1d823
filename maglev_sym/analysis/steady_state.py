"""The steady angle error a model error leaves: the closed loop's rest point, from the C.

For a constant reference r = (y, 0, 0, 0) the true plant (paper's parameters) rests at
x = (x1, 0, x3_eq(x1)) -- x2 = 0 and x1'' = 0 fix the current -- and the rest point is
where the controller's voltage (computed on its *wrong* model) also keeps x3' = 0:

    g(x1) = f3((x1, 0, x3_eq(x1)), u_ctrl(x1, 0, x3_eq(x1); r, model)) = 0.

:func:`rest_error` solves g = 0 with Brent's method near y (the generated C evaluates
u_ctrl and the plant), so it works for every stateless controller of the registry.
To first order in the model error eps, for the (s + omega)^3 loops (nested unsaturated,
linearizing): u = (y''' + v - h^)/p^ with v = -omega^3 e1 - 3 omega^2 e2 - 3 omega e3^,
and at rest e2 = 0, e3^ = F3^ - F3 = -(alpha2^ - alpha2) cos x1 + (alpha1^ - alpha1)
x3^2/sin^2 x1; the rest condition h + p u = 0 (x1''' = 0) with the wrong h^, p^ gives

    omega^3 e1 = -3 omega e3^ - (h^ + p^ u_eq) + 0,

whose first term is the F3 bias: e1 = 3 eps alpha2 cos x1 / omega^2 for an error eps
in m (alpha2) or -eps in Ce (alpha1; at rest alpha1 x3^2/sin^2 x1 = alpha2 cos x1), and
whose second term is the jerk-channel mismatch divided by omega^3 (R, L).  The
module measures both: the exact rest point, and :func:`bias_term` (the first term).
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers import default_gains, get_controller
from ..plants import default_plant
from ..runtime.bindings import load_library
from ..runtime.parameters import PlantParams
from ..symbolic.equilibrium import equilibrium_current

__all__ = ["rest_error", "bias_term", "first_order", "stateless"]


def _gains(controller: str, omega: float | None):
    g = default_gains(controller, default_plant())
    if omega is not None:
        g = g.replace(omega=float(omega))
    return np.asarray(g.as_array() if hasattr(g, "as_array") else tuple(g), dtype=float)


def rest_error(controller: str, errors: dict, y: float = 0.4, omega: float | None = None,
               half_width: float = 0.3, n_scan: int = 601) -> float | None:
    """x1 - y at the closed loop's rest point nearest y, with the controller's model wrong
    by ``errors`` (``{"m": 0.05}``: +5 %), or None if g has no sign change within
    +-``half_width`` of y or the controller's function takes other inputs (a state).

    Raises
    ------
    ValueError
        If ``controller`` is not registered or ``errors`` names an unknown parameter.
    """
    import scipy.optimize


    name = get_controller(controller).name
    lib = load_library()
    if not stateless(name):
        return None  # a law with a controller state (integral action...): no such rest point
    plant = PlantParams().as_array()
    model = PlantParams().perturbed(**errors).as_array()
    gains = _gains(name, omega)
    ref = np.array([y, 0.0, 0.0, 0.0])

    def g(x1):
        x = np.array([x1, 0.0, equilibrium_current(float(x1))])
        st, u = lib.call_status(name, x, ref, model, gains)
        if st != 0:
            return math.nan
        return float(lib.call("plant_rhs", x, u, plant)[2])

    xs = np.linspace(y - half_width, y + half_width, n_scan)
    xs = xs[np.sin(xs) > 1e-3]
    gs = np.array([g(v) for v in xs])
    ok = np.isfinite(gs[:-1]) & np.isfinite(gs[1:]) & (np.sign(gs[:-1]) != np.sign(gs[1:]))
    idx = np.flatnonzero(ok)
    if not idx.size:
        return None
    k = idx[np.argmin(np.abs(xs[idx] - y))]
    root = scipy.optimize.brentq(g, xs[k], xs[k + 1], xtol=1e-14)
    return float(root - y)


def stateless(controller: str) -> bool:
    """Whether the generated law is u(x, ref, plant, gains) on the plant's state alone (no
    controller state), the form :func:`rest_error` solves."""
    ins = load_library().functions[get_controller(controller).name]["inputs"]
    return ([i["name"] for i in ins] == ["x", "ref", "plant", "gains"]
            and ins[0]["length"] == default_plant().n)


def bias_term(name: str, eps: float, omega: float = 1.0, y: float = 0.4) -> float:
    """3 e3^ / omega^2 with the sign of e1: the F3-bias part of the first-order rest error
    of the (s + omega)^3 loops for a relative error ``eps`` in ``name`` (m or Ce; 0 for
    the parameters that do not enter F3)."""
    a2c = PlantParams().alpha2 * math.cos(y)
    sign = {"m": 1.0, "Ce": -1.0}.get(name, 0.0)
    return sign * 3.0 * eps * a2c / omega**2


def first_order(controller: str, name: str, omega: float | None = None, y: float = 0.4,
                h: float = 1e-4) -> float | None:
    """d(x1 - y)/d eps at eps = 0 (central difference of :func:`rest_error`, step h)."""
    a = rest_error(controller, {name: h}, y, omega)
    b = rest_error(controller, {name: -h}, y, omega)
    if a is None or b is None:
        return None
    return (a - b) / (2 * h)
