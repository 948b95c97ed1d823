"""What a rig's sensors do to the measured states: noise, ADC quantisation, delay.

:class:`SensorModel` turns the true measured states at each sample into what the firmware
step reads: Gaussian noise (seeded, per measured state, in its unit), then a saturating
ADC of ``adc_bits`` over the plant's declared physical range of that state
(``Plant.state_range``: the LSB is the range over 2^bits), then a delay of whole samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SensorModel", "Sensor"]


@dataclass(frozen=True)
class SensorModel:
    """The sensor model of a firmware simulation.

    Parameters
    ----------
    noise : tuple of float
        Standard deviation of the noise of each measured state, in its unit (``()``: none).
    adc_bits : int, optional
        ADC resolution over the declared physical range of each measured state (None: no
        quantisation).
    delay : int
        Delay in samples (0: the firmware reads the state of this sample).
    seed : int
        Seed of the noise (numpy ``default_rng``).
    """

    noise: tuple = ()
    adc_bits: int | None = None
    delay: int = 0
    seed: int = 0

    def checked(self, plant) -> SensorModel:
        """This model, validated for ``plant`` (ValueError naming the field and why)."""
        nm = len(plant.measured)
        noise = tuple(self.noise)
        if noise and len(noise) != nm:
            raise ValueError(f"sensor noise needs {nm} standard deviations (one per measured "
                             f"state: {', '.join(plant.measured)}), got {len(noise)}")
        for v in noise:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f"sensor noise must be finite and >= 0, got {v!r}")
        if self.adc_bits is not None and (isinstance(self.adc_bits, bool) or
                                          not isinstance(self.adc_bits, int) or
                                          not 1 <= self.adc_bits <= 32):
            raise ValueError(f"sensor adc_bits must be an int in [1, 32], got {self.adc_bits!r}")
        for name in ("delay", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"sensor {name} must be an int >= 0, got {v!r}")
        return self


class Sensor:
    """A running :class:`SensorModel` for one plant (its state: the noise generator and the
    delay line)."""

    def __init__(self, model: SensorModel, plant, measured: tuple[int, ...]):
        self.model = model.checked(plant)
        self.measured = list(measured)
        self.rng = np.random.default_rng(model.seed)
        self.noise = np.array(model.noise, dtype=float) if model.noise else None
        lo = np.array([plant.state_range[i][0] for i in measured])
        hi = np.array([plant.state_range[i][1] for i in measured])
        self.lo, self.hi = lo, hi
        self.lsb = None if model.adc_bits is None else (hi - lo) / 2.0 ** model.adc_bits
        self.line: list[np.ndarray] = []

    def _convert(self, x: np.ndarray) -> np.ndarray:
        y = np.array(x, dtype=float)[self.measured]
        if self.noise is not None:
            y = y + self.noise * self.rng.standard_normal(len(y))
        if self.lsb is not None:
            codes = np.clip(np.round((y - self.lo) / self.lsb), 0, 2.0 ** self.model.adc_bits - 1)
            y = self.lo + codes * self.lsb
        return y

    def sample(self, x: np.ndarray) -> np.ndarray:
        """What the firmware reads at this sample, given the true state ``x``."""
        self.line.append(self._convert(x))
        if len(self.line) > self.model.delay + 1:
            self.line.pop(0)
        return self.line[0]
