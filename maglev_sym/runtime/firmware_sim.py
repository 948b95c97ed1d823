"""The closed loop the firmware runs: the generated step function on sampled measurements.

``simulate(..., backend="firmware")`` (or ``"firmware_f32"``) runs this loop: at every
sample the :class:`~maglev_sym.runtime.sensor.Sensor` turns the true state into the
measurements, the generated ``<prefix><controller>_step`` (the very function a firmware
calls: observer, law, voltage limit, controller states) returns u, and the plant advances
over the sample period with u held, by the generated RK4 ``<prefix>fw_plant_advance`` at
the step ``dt``.  The run stops (``out_of_range``) when the true state leaves the plant's
declared physical range: the rig's mechanical limits, which a saturated ADC cannot see.
The logs are those of the zero-order-hold simulator: one row per dt.
"""

from __future__ import annotations

import numpy as np

from ..spec.status import Status
from .bindings import load_library
from .firmware_bindings import FirmwareController, measured_indices, plant_advance
from .sensor import Sensor, SensorModel

__all__ = ["run_firmware", "FIRMWARE_BACKENDS"]

#: the simulate backends of this loop and the precision of the step each runs
FIRMWARE_BACKENDS = {"firmware": "double", "firmware_f32": "float"}


def run_firmware(plant, controller: str, reference: str, x0, params, controller_params,
                 gains, refp, dt: float, n: int, hold: int, u_max, *, backend: str = "firmware",
                 sensor: SensorModel | None = None, observer_bandwidth=None):
    """Run the firmware loop; return ``(status, t, x, u, x1_ref, energy, t_stop)``.

    Parameters
    ----------
    plant : Plant
    controller, reference : str
        Registered names.
    x0, params, controller_params, gains, refp : arrays
        The initial state, the simulated plant's and the controller's parameters, the
        gains and the reference's parameters.
    dt : float
        RK4 step, s.
    n, hold : int
        Steps of dt, and steps per sample period (0: every step).
    u_max : float or None
        Voltage limit, V.
    backend : {"firmware", "firmware_f32"}
        The double or the float step.
    sensor : SensorModel, optional
        Noise, quantisation, delay (default: exact measurements of this sample).
    observer_bandwidth : float, optional
        rad/s (default: the plant's).
    """
    hold = max(int(hold), 1)
    ctrl = FirmwareController(controller, plant, precision=FIRMWARE_BACKENDS[backend],
                              params=controller_params, gains=gains, u_max=u_max,
                              observer_bandwidth=observer_bandwidth, sample_period=hold * dt)
    sens = Sensor(sensor or SensorModel(), plant, measured_indices(plant))
    lib = load_library(None, "double", plant)
    ref_name = f"ref_{reference}"
    refp = np.asarray(refp, dtype=float)
    lo, hi = (np.array(b, dtype=float) for b in zip(*plant.state_range))
    T, X, U, XR, E = [], [], [], [], []
    x = np.array(x0, dtype=float)
    energy, u, status, t_stop = 0.0, 0.0, 0, n * dt
    for k in range(n + 1):
        t = k * dt
        r = lib.call(ref_name, np.array([t]), refp)
        if k % hold == 0:
            status, u = ctrl.step_status(sens.sample(x), r)
            if status != 0:
                t_stop = t
                break
        T.append(t)
        X.append(x)
        U.append(u)
        XR.append(r[0])
        E.append(energy)
        if k == n:
            break
        status, x_next = plant_advance(x, u, params, dt, 1, plant=plant)
        if status == 0 and not np.all((x_next >= lo) & (x_next <= hi)):
            # the rig's own limit (the beam at its stop, the ball at the end of its travel),
            # whatever the sensor reads: a saturated ADC keeps the measurement in range
            status = int(Status.ERR_RANGE)
        if status != 0:
            t_stop = t + dt if status == Status.ERR_RANGE else t
            break
        energy += u * u * dt  # u is held over the step: int u^2 dt exactly
        x = x_next
    X = np.array(X).reshape(-1, plant.n)
    return status, np.array(T), X, np.array(U), np.array(XR), np.array(E), t_stop
