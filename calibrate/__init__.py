"""twr.calibrate — IMU sensor-error-model calibration, biquad filtering, Mahony fusion.

Public API::

    calibrate.Mahony(kp=0.15, ki=0.001, sample_rate=100.0)   # .update(gyr, acc, dt=None), .run(G, A)
    calibrate.multipos.calibrate(t, acc, gyr)                # -> ImuCalibration (hand-turned poses)
    calibrate.ferraris.calibrate(t, acc, gyr, sections=None) # six faces and three turns
    calibrate.ImuCalibration.load(path)                      # .apply(acc, gyr), .to_json()
    calibrate.biquad.design(cutoff_hz, sample_rate_hz)       # Butterworth biquad; Biquad streams
    calibrate.allan.noise_parameters(x, fs)                  # Allan deviation, random walk, bias instability
"""

from .mahony import Mahony
from .model import ImuCalibration, TriadCalibration

__all__ = ["ImuCalibration", "Mahony", "TriadCalibration"]
