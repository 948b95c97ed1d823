"""What a rig's sensors do to each controller, through the firmware step it would run.

Every registered controller on every plant, the default sine, ZOH 5 ms, |u| <= 30 V,
10 s, with ``simulate(backend="firmware")`` (the generated step: measurements x1 and x3,
the derived observer for the rate) under five sensor models: exact, noise, a 12-bit ADC
over the declared range, one sample of delay, and all three.  Prints a Markdown table of
the tail RMS tracking error (last 2 s) and the peak |u|; docs/FIRMWARE_STEP.md quotes it.

    python examples/firmware_sensor_study.py
"""

from __future__ import annotations

import numpy as np

import maglev_sym as ms
from maglev_sym.controllers import controllers
from maglev_sym.plants import plants


def sensor_models(plant):
    """The five sensor models: noise of 1e-4 of the position range and 10 mA."""
    lo, hi = plant.state_range[0]
    noise = (1e-4 * (hi - lo), 0.01)
    return {"exact": None,
            "noise": ms.SensorModel(noise=noise, seed=1),
            "12-bit ADC": ms.SensorModel(adc_bits=12),
            "1-sample delay": ms.SensorModel(delay=1),
            "all three": ms.SensorModel(noise=noise, adc_bits=12, delay=1, seed=1)}


def cell(r) -> str:
    if not r.completed:
        return f"{r.status} at {r.t_stop:.2f} s"
    e = r.x[-2000:, 0] - r.x1_ref[-2000:]
    return f"{np.sqrt(np.mean(e ** 2)):.2e} / {r.metrics['max_abs_u']:.1f}"


def main() -> None:
    for plant in plants().values():
        models = sensor_models(plant)
        unit = plant.state[0].unit
        print(f"\n{plant.name}: tail RMS [{unit}] / peak |u| [V]\n")
        print("| controller | " + " | ".join(models) + " |")
        print("|---|" + "---|" * len(models))
        for c in controllers():
            row = [cell(ms.simulate(c, "sine", plant=plant.name, sample_period=5e-3,
                                    u_max=30.0, backend="firmware", sensor=s))
                   for s in models.values()]
            print(f"| {c} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
