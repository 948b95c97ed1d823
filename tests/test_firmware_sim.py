"""simulate(backend="firmware" / "firmware_f32"): the generated step in closed loop on the
sensor model's measurements; the sensor model itself; the sine oscillator; the declared
physical ranges."""

from __future__ import annotations

import math

import numpy as np
import pytest

import maglev_sym as ms
from maglev_sym.controllers import controllers
from maglev_sym.embedded.oscillator import oscillator_error
from maglev_sym.plants import plants
from maglev_sym.references import REFERENCES
from maglev_sym.runtime.firmware_bindings import SineOscillator, measured_indices
from maglev_sym.runtime.firmware_sim import FIRMWARE_BACKENDS
from maglev_sym.runtime.sensor import Sensor, SensorModel

PLANTS = list(plants().values())
CONTROLLERS = list(controllers().values())


def _tail_rms(r, n=1000):
    e = r.x[-n:, 0] - r.x1_ref[-n:]
    return float(np.sqrt(np.mean(e ** 2)))


@pytest.mark.parametrize("backend", list(FIRMWARE_BACKENDS))
@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_firmware_loop_tracks_as_the_full_state_loop(plant, backend):
    """Every controller, ZOH 5 ms, |u| <= 30 V, exact measurements of x1 and x3 only: the run
    completes and its tail error is within 25 % (+ a floor of 1e-3 of the reference's
    amplitude) of the zero-order-hold simulator's with the full state.  Kills: an
    observer or a law fed the wrong state (the loop diverges or its error grows by
    orders), a step run at the wrong period."""
    amp = plant.default_reference(REFERENCES["sine"])[1]
    for c in CONTROLLERS:
        kw = dict(plant=plant.name, sample_period=5e-3, u_max=30.0, t_final=6.0)
        full = ms.simulate(c.name, "sine", **kw)
        fw = ms.simulate(c.name, "sine", backend=backend, **kw)
        assert full.completed and fw.completed, (c.name, full.status, fw.status)
        assert _tail_rms(fw) <= 1.25 * _tail_rms(full) + 1e-3 * amp, c.name
        assert fw.x.shape == full.x.shape and np.array_equal(fw.t, full.t)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_sensor_noise_is_seeded(plant):
    """The same seed gives the same run, another seed another; noise changes the run.
    Kills: an unseeded generator, a noise that is never added."""
    c = CONTROLLERS[0].name
    lo, hi = plant.state_range[0]
    sd = (1e-4 * (hi - lo), 1e-3)
    kw = dict(plant=plant.name, sample_period=5e-3, u_max=30.0, t_final=1.0, backend="firmware")
    a = ms.simulate(c, "sine", sensor=SensorModel(noise=sd, seed=1), **kw)
    b = ms.simulate(c, "sine", sensor=SensorModel(noise=sd, seed=1), **kw)
    d = ms.simulate(c, "sine", sensor=SensorModel(noise=sd, seed=2), **kw)
    clean = ms.simulate(c, "sine", **kw)
    assert np.array_equal(a.u, b.u)
    assert not np.array_equal(a.u, d.u) and not np.array_equal(a.u, clean.u)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_sensor_quantises_on_the_adc_grid_and_delays(plant):
    """The sensor's output is lo + code * LSB with an integer code in [0, 2^bits - 1]
    (saturating at the ends of the declared range), and a delay of d samples returns the
    measurement of d samples ago.  Kills: a rounding to the grid of 0 instead of lo, no
    saturation, a delay off by one."""
    m = measured_indices(plant)
    bits = 12
    s = Sensor(SensorModel(adc_bits=bits), plant, m)
    rng = np.random.default_rng(0)
    lo = np.array([plant.state_range[i][0] for i in m])
    hi = np.array([plant.state_range[i][1] for i in m])
    lsb = (hi - lo) / 2 ** bits
    for _ in range(200):
        x = np.zeros(plant.n)
        x[list(m)] = lo - 0.1 * (hi - lo) + 1.2 * (hi - lo) * rng.random(len(m))
        y = s.sample(x)
        code = (y - lo) / lsb
        assert np.allclose(code, np.round(code), atol=1e-6)
        assert np.all(code >= 0) and np.all(code <= 2 ** bits - 1)
        inside = (x[list(m)] >= lo) & (x[list(m)] <= hi - lsb)
        assert np.all((np.abs(y - x[list(m)]) <= lsb / 2 + 1e-15)[inside])
    d = Sensor(SensorModel(delay=2), plant, m)
    xs = [np.full(plant.n, float(k)) for k in range(6)]
    got = [d.sample(x)[0] for x in xs]
    assert got == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_bad_sensor_and_backend_arguments_are_refused(plant):
    """One ValueError each, naming the field: the wrong number of noise values, a negative
    or NaN one, adc_bits 0, a negative delay, a sensor with the C backend, an unknown
    backend."""
    kw = dict(plant=plant.name, t_final=0.1, backend="firmware")
    cases = [(SensorModel(noise=(1.0,)), "noise needs"), (SensorModel(noise=(-1.0, 0.0)), ">= 0"),
             (SensorModel(noise=(math.nan, 0.0)), "finite"), (SensorModel(adc_bits=0), "adc_bits"),
             (SensorModel(delay=-1), "delay")]
    for sensor, msg in cases:
        with pytest.raises(ValueError, match=msg):
            ms.simulate("nested", "sine", sensor=sensor, **kw)
    with pytest.raises(ValueError, match="firmware backends only"):
        ms.simulate("nested", "sine", plant=plant.name, t_final=0.1, sensor=SensorModel())
    with pytest.raises(ValueError, match="backend must be"):
        ms.simulate("nested", "sine", plant=plant.name, t_final=0.1, backend="fw")


@pytest.mark.parametrize("precision", ("double", "float"))
def test_the_oscillator_equals_the_exact_sine(precision):
    """Over 2^16 samples (64 anchors at 1 kHz) the oscillator's y* and its derivatives are
    within 256 rounding errors of their scale of the exact sine (long double) at t = k Ts
    (measured: 68 in float, on y*'; the rounding of up to 1024 rotations between anchors
    is a random walk of ~32 u).  Kills: a derivative with the wrong sign or phase, the
    wrong rotation.  (A missing anchor is invisible here: the rounded rotation's phase
    drifts 3e-9 rad over 2^16 float samples; docs/FIRMWARE_STEP.md gives a day's error.)"""
    r = oscillator_error(precision, 1 << 16)
    u = 2.0 ** -53 if precision == "double" else 2.0 ** -24
    scale = [0.5, 0.1 * math.pi / 4, 0.1 * (math.pi / 4) ** 2, 0.1 * (math.pi / 4) ** 3]
    for k in range(4):
        assert r[f"d{k}"] <= 256 * u * scale[k], (k, r)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_oscillator_through_ctypes_matches_the_reference_function(plant):
    """The Python binding of the oscillator gives the checked API's ref_sine at each
    sample (double): the same y* the firmware loop uses.  Kills: fields of the ref struct
    out of order."""
    from maglev_sym.runtime.bindings import load_library

    refp = np.array(plant.default_reference(REFERENCES["sine"]), dtype=float)
    osc = SineOscillator(refp, 1e-3, plant=plant.name)
    lib = load_library(None, "double", plant)
    for k in range(3000):
        got = osc.next()
        want = lib.call("ref_sine", np.array([k * 1e-3]), refp)
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * abs(refp[1])), k


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_declared_range_holds_the_nominal_state_and_the_references(plant):
    """Each plant's physical range contains its nominal state and every default reference
    (with its first derivative as the rate); the measured states are declared states.
    Kills: a range that refuses the plant's own operating point."""
    assert len(plant.state_range) == plant.n
    names = [f.name for f in plant.state]
    assert set(plant.measured) <= set(names)
    for i, f in enumerate(plant.state):
        lo, hi = plant.state_range[i]
        assert lo < f.default < hi or (lo <= f.default <= hi), f.name
    t = np.linspace(0, 20, 2001)
    from maglev_sym.runtime.bindings import load_library

    lib = load_library(None, "double", plant)
    for ref in REFERENCES.values():
        refp = np.array(plant.default_reference(ref), dtype=float)
        r = np.array([lib.call(f"ref_{ref.name}", np.array([tk]), refp) for tk in t])
        for k in (0, 1):
            lo, hi = plant.state_range[k]
            assert np.all((r[:, k] >= lo) & (r[:, k] <= hi)), (ref.name, k)


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.name)
def test_the_run_stops_where_the_true_state_leaves_the_physical_range(plant):
    """A 3-bit ADC saturates inside the range (its top code reads 7/8 of it), so the step
    never sees the position leave; the run must still stop, out_of_range, when the true
    state does (the rig's stop), with every logged state inside the range.  Kills: a loop
    that trusts the measurements alone (the ball then falls for metres)."""
    lo, hi = plant.state_range[0]
    x0 = [f.default for f in plant.state]
    x0[1] = 0.5 * plant.state_range[1][1]  # moving fast towards the top of the range
    r = ms.simulate(CONTROLLERS[0].name, "sine", plant=plant.name, x0=x0, sample_period=5e-3,
                    u_max=1e-3, t_final=5.0, backend="firmware",
                    sensor=SensorModel(adc_bits=3))
    assert r.status == "out_of_range" and r.t_stop < 5.0, (r.status, r.t_stop)
    assert np.all((r.x[:, 0] >= lo) & (r.x[:, 0] <= hi))
