"""MPU9250 datasheet figures (PS-MPU-9250A-01, Table B.2 of the thesis) shared by the
calibration and the simulator."""

from twr.models.constants import G  # noqa: F401  (standard gravity [m/s²], re-exported)

GYRO_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}
ACCEL_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}


def accel_si_per_count(fs_g: int) -> float:
    """m/s² per count at the ±``fs_g`` g range."""
    return G / ACCEL_LSB_PER_G[fs_g]


def gyro_si_per_count(fs_dps: int) -> float:
    """rad/s per count at the ±``fs_dps`` °/s range."""
    import math

    return math.radians(1.0) / GYRO_LSB_PER_DPS[fs_dps]
