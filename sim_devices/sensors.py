"""The current sensor of the motor rig and the robots, a Hall-effect ACS712 behind the
board's 12-bit ADC: the numbers the simulated board's (``firmware/sim``) is configured with."""

from __future__ import annotations

from dataclasses import dataclass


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
