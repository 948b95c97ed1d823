"""The one equilibrium function: the generated plant is at rest there, and it refuses
angles where no real current holds the beam."""

from __future__ import annotations

import numpy as np
import pytest

from maglev_sym.plants import get_plant, plants
from maglev_sym.runtime.parameters import PlantParams
from maglev_sym.symbolic.equilibrium import equilibrium, equilibrium_current


@pytest.mark.parametrize("angle", [-1.2, -0.1, 0.05, 0.4, 1.5])
def test_the_generated_plant_is_at_rest_at_the_equilibrium(lib, angle):
    params = PlantParams().perturbed(m=0.3, R=-0.2)
    current, voltage = equilibrium(angle, params)
    xdot = lib.call("plant_rhs", [angle, 0.0, current], [voltage], params.as_array())
    # |x2'| relative to the gravity term it balances; x3' relative to R x3 / L
    gravity = params.m * params.g * params.r * np.cos(angle) / params.J
    assert abs(xdot[0]) == 0.0 and abs(xdot[1]) <= 1e-12 * gravity
    assert abs(xdot[2]) <= 1e-12 * params.R * current / params.L
    assert current > 0 and voltage == pytest.approx(params.R * current, rel=1e-15)


def test_vectorised_and_scalar_agree():
    angles = np.linspace(-1.0, 1.0, 7)
    many = equilibrium_current(angles)
    assert many.shape == angles.shape
    assert [equilibrium_current(a) for a in angles] == list(many)


@pytest.mark.parametrize("angle", [2.0, -1.6, np.pi])
def test_no_equilibrium_where_cos_is_negative(angle):
    with pytest.raises(ValueError, match="no equilibrium"):
        equilibrium_current(angle)


@pytest.mark.parametrize("plant", list(plants()))
def test_equilibrium_state_is_a_rest_point_of_the_vector_field(plant):
    """Kills: a wrong slot for the current, a nonzero rate, another plant's parameters."""
    import sympy as sp

    from maglev_sym import equilibrium_state

    P = get_plant(plant)
    y = float(P.state[0].default)
    x = equilibrium_state(y, plant=plant)
    assert len(x) == P.n and x[0] == y and all(v == 0.0 for v in x[1:-1])
    _, u_eq = equilibrium(y, plant=plant)
    f = P.vector_field().subs(dict(zip(P.params.symbols, P.params.defaults)))
    f = f.subs(dict(zip(P.state_symbols, x))).subs(P.u, float(u_eq))
    assert max(abs(float(sp.N(v))) for v in f) < 1e-9


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "0.4", True, None])
def test_equilibrium_state_refuses_what_is_not_a_finite_real(bad):
    from maglev_sym import equilibrium_state

    with pytest.raises(ValueError, match="output must be"):
        equilibrium_state(bad)
