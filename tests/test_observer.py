"""The derived observer (maglev_sym/symbolic/observer.py) and its generated C: the
discrete matrices recomputed independently (scipy), the error dynamics' eigenvalues, the
refusals of plants without the structure, and the convergence of the estimate in closed
loop through the generated step."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp

from maglev_sym.controllers import controllers
from maglev_sym.plants import plants
from maglev_sym.plants.base import Plant
from maglev_sym.references import REFERENCES
from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.firmware_bindings import FirmwareController, measured_indices, plant_advance
from maglev_sym.symbolic.equilibrium import equilibrium_state
from maglev_sym.symbolic.observer import LAMBDA, OMEGA_O, TS, derive_observer

PLANTS = list(plants().values())


def _numeric(obs, plant, ts, wo):
    env = dict(zip(plant.params.symbols, plant.params.defaults))
    env.update({TS: ts, OMEGA_O: wo, LAMBDA: math.exp(-wo * ts)})
    return {k: np.array(getattr(obs, k).subs(env), dtype=float)
            for k in ("A", "Ad", "B0", "B1", "L")}


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
@pytest.mark.parametrize("ts, wo", [(1e-3, 50.0), (5e-3, 100.0), (2e-2, 7.0)])
def test_discrete_matrices_and_poles_recomputed_independently(plant, ts, wo):
    """Ad = expm(A Ts), B0 and B1 the first-order-hold integrals (scipy quadrature), and
    every eigenvalue of (I - L C) Ad at exp(-omega_o Ts).  Kills: B0 and B1 swapped, a
    zero-order hold in place of the first-order one, a wrong Ackermann polynomial, L
    placed for the predictor form instead of the current estimator."""
    obs = derive_observer(plant)
    m = _numeric(obs, plant, ts, wo)
    A = m["A"]
    assert np.allclose(m["Ad"], scipy.linalg.expm(A * ts), rtol=1e-14, atol=1e-15)
    for key, w in (("B0", lambda s: 1 - s / ts), ("B1", lambda s: s / ts)):
        for i in range(obs.n):
            for j in range(obs.n):
                q = scipy.integrate.quad(
                    lambda s, i=i, j=j, w=w: scipy.linalg.expm(A * (ts - s))[i, j] * w(s),
                    0, ts)[0]
                assert math.isclose(m[key][i, j], q, rel_tol=1e-10, abs_tol=1e-15), (key, i, j)
    C = np.zeros((1, obs.n))
    C[0, obs.measured_chain] = 1
    M = (np.eye(obs.n) - m["L"] @ C) @ m["Ad"]
    eig = np.linalg.eigvals(M)
    # a repeated eigenvalue is ill-conditioned: rounding moves it by ~sqrt(eps) |lambda|
    assert np.allclose(eig, math.exp(-wo * ts), atol=1e-6), eig


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_chain_is_the_unmeasured_rate_and_its_measured_position(plant):
    """The derivation finds the observed chain from the declarations: the measured states
    whose derivative depends on an unmeasured one, and those; phi is free of them.
    Kills: a chain that misses the measured position (no output to correct with)."""
    obs = derive_observer(plant)
    hidden = [i for i in range(plant.n) if i not in measured_indices(plant)]
    assert set(hidden) <= set(obs.chain)
    assert obs.chain[obs.measured_chain] in measured_indices(plant)
    xs = plant.state_symbols
    assert not any(obs.phi[r].has(xs[i]) for r in range(obs.n) for i in hidden)


def _variant(plant, **changes):
    fields = {f: getattr(plant, f) for f in plant.__dataclass_fields__}
    fields.update(changes)
    return Plant(**fields)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_plants_without_the_structure_are_refused(plant):
    """No measured states, an unknown name, an unmeasured state entering nonlinearly, or
    no chain to observe (everything measured): a ValueError naming why."""
    xs = plant.state_symbols
    with pytest.raises(ValueError, match="no measured"):
        derive_observer(_variant(plant, measured=()))
    with pytest.raises(ValueError, match="not states"):
        derive_observer(_variant(plant, measured=("x9",)))
    f0 = plant.vector_field

    def rate_squared():  # x2 enters x1' as its square: no linear error dynamics
        f = f0()
        return sp.Matrix([xs[1] ** 2] + list(f[1:]))

    with pytest.raises(ValueError, match="not affine"):
        derive_observer(_variant(plant, vector_field=rate_squared))
    with pytest.raises(ValueError, match="exactly one measured"):
        derive_observer(_variant(plant, measured=tuple(f.name for f in plant.state)))


@pytest.mark.parametrize("precision", ("double", "float"))
@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_estimate_converges_in_closed_loop(plant, precision):
    """The plant starts moving (a rate the observer does not know: it starts at 0) and the
    loop runs on the generated step and plant: the rate error is at least half the initial
    one at the first sample and decays below the bound (k + 1) lambda^k |e0| + r, where r
    = 5e-3 |e0| bounds the first-order-hold residual (O(Ts^3 phi''); measured 2.1e-3 |e0|
    on the ball, whose phi varies fastest).  Kills: an observer without phi (on the sine,
    phi = y*'' gives a rate bias ~ |y*''| Ts / (1 - lambda): 2.4e-2 |e0| on the ball), a
    gain with the wrong sign or size, the previous phi reused as this one."""
    c = next(iter(controllers().values()))
    ts, dt = 5e-3, 1e-3
    fc = FirmwareController(c.name, plant.name, precision=precision, sample_period=ts,
                            u_max=30.0)
    lam = math.exp(-plant.observer_bandwidth * ts)
    refp = np.array(plant.default_reference(REFERENCES["sine"]), dtype=float)
    x = np.array(equilibrium_state(refp[0], None, plant), dtype=float)
    e0 = 0.0025 * plant.state_range[1][1]
    x[1] = e0  # 0.25 % of the declared rate range (the ball at 5 mm/s stays within its travel)
    lib = load_library(None, "double", plant)
    meas = list(measured_indices(plant))
    errs = []
    for k in range(200):
        u = fc.step(x[meas], lib.call("ref_sine", np.array([k * ts]), refp))
        errs.append(abs(fc.state()[1] - x[1]))
        s, x = plant_advance(x, u, plant.params.defaults, dt, 5, plant=plant)
        assert s == 0
    errs = np.array(errs)
    assert errs[0] >= 0.5 * e0
    k = np.arange(len(errs))
    floor = 5e-3 * e0 + (1e-4 * e0 if precision == "float" else 0.0)
    assert np.all(errs <= 2.0 * (k + 1) * lam ** k * e0 + floor), np.max(
        errs - 2.0 * (k + 1) * lam ** k * e0)
    assert errs[-1] <= floor
