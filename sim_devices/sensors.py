"""The current sensor of the motor rig and the robots: a Hall-effect ACS712 behind the
board's 12-bit ADC."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


ADC_MAX = 2**12 - 1  # the 12-bit ADC's full scale [count]


@dataclass
class CurrentSensor:
    """Hall-effect current sensor (ACS712-like) read by a 12-bit ADC."""

    offset_a: float = 0.02
    # rms noise of one reading [A]: the ACS712-05B's 21 mV peak-to-peak at 185 mV/A is
    # about 0.11 A p-p, 0.02 .. 0.03 A rms behind the board's filter; the motor rig's
    # firmware averages ten of them (1 ms each) per 100 Hz sample
    noise_a: float = 0.03
    lsb_a: float = 3.3 / 4096 / 0.185  # 185 mV/A behind a 3.3 V 12-bit ADC

    zero_count: int = 2048  # the ADC at 0 A (the sensor's output sits at mid-supply)

    def read(self, current_a: float, rng: np.random.Generator) -> float:
        """One reading as the firmware converts it [A]."""
        return (self.adc(current_a, rng) - self.zero_count) * self.lsb_a

    def adc(self, current_a: float, rng: np.random.Generator) -> int:
        """One reading in ADC counts (0 .. 4095)."""
        value = current_a + self.offset_a + self.noise_a * rng.standard_normal()
        return min(ADC_MAX, max(0, round(value / self.lsb_a) + self.zero_count))
