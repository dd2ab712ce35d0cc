"""Second-order low-pass (one biquad), as the thesis filters the MPU9250 (Appendix C.2.1).

Designed with ``scipy.signal.butter``; :class:`Biquad` filters a stream chunk by chunk
with its state carried (``scipy.signal.sosfilt`` with ``zi``), so chunked output equals
one-shot output; the group delay it adds is reported; ``coefficients`` are the five
numbers the firmware needs (a0 = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class BiquadDesign:
    cutoff_hz: float
    sample_rate_hz: float
    sos: np.ndarray  # (1, 6): b0 b1 b2 a0 a1 a2

    @property
    def coefficients(self) -> dict:
        b0, b1, b2, _, a1, a2 = (float(x) for x in self.sos[0])
        return {"b0": b0, "b1": b1, "b2": b2, "a1": a1, "a2": a2}

    def group_delay_s(self, freq_hz: float = 0.0) -> float:
        """Group delay [s] at ``freq_hz`` (default: DC, where it is largest for Butterworth)."""
        b, a = self.sos[0, :3], self.sos[0, 3:]
        w = np.array([max(freq_hz, 1e-6 * self.sample_rate_hz)])
        _, gd = signal.group_delay((b, a), w=w, fs=self.sample_rate_hz)
        return float(gd[0]) / self.sample_rate_hz

    def to_dict(self) -> dict:
        return {"cutoff_hz": self.cutoff_hz, "sample_rate_hz": self.sample_rate_hz,
                "coefficients": self.coefficients, "group_delay_s": self.group_delay_s(),
                "design": "Butterworth, 2nd order, scipy.signal.butter"}


def design(cutoff_hz: float, sample_rate_hz: float) -> BiquadDesign:
    if not 0 < cutoff_hz < sample_rate_hz / 2:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie between 0 and Nyquist "
                         f"({sample_rate_hz / 2:g} Hz)")
    sos = signal.butter(2, cutoff_hz, btype="low", fs=sample_rate_hz, output="sos")
    return BiquadDesign(cutoff_hz, sample_rate_hz, sos)


class Biquad:
    """Streaming filter over (N, C) chunks (C channels filtered independently)."""

    def __init__(self, d: BiquadDesign, channels: int = 3) -> None:
        self.design = d
        self._zi = np.zeros((1, 2, channels))
        self._primed = False

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, float)
        if not self._primed and len(x):  # start settled on the first sample, no step transient
            self._zi = signal.sosfilt_zi(self.design.sos)[:, :, None] * x[0][None, None, :]
            self._primed = True
        y, self._zi = signal.sosfilt(self.design.sos, x, axis=0, zi=self._zi)
        return y

