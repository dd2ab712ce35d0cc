"""The current sensor of the motor rig and the robots: a Hall-effect ACS712 behind the
board's 12-bit ADC."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class CurrentSensor:
    """Hall-effect current sensor (ACS712-like) read by a 12-bit ADC."""

    offset_a: float = 0.02
    noise_a: float = 0.01
    lsb_a: float = 3.3 / 4096 / 0.185  # 185 mV/A behind a 3.3 V 12-bit ADC

    def read(self, current_a: float, rng: np.random.Generator) -> float:
        value = current_a + self.offset_a + self.noise_a * rng.standard_normal()
        return round(value / self.lsb_a) * self.lsb_a
