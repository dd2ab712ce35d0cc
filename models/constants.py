"""The constants of the thesis's robots, each defined here once (a test greps the sources).

* :data:`G` — standard gravity [m/s²].
* :data:`COUNTS_PER_REV` — encoder counts per output-shaft revolution: 64 CPR × the
  30:1 gearbox; the wire protocol's unit (``link.catalog``), re-exported here.
* :data:`PWM_FULL` — the Due's 12-bit PWM (``analogWriteResolution(12)``) full scale.
* :data:`TABLE_B1` — the motor's datasheet (Table B.1).
* :data:`APPENDIX_C` — the motor as the thesis identified it (C.12, C.15), output shaft.
"""

from __future__ import annotations

from dataclasses import dataclass

from twr.link.catalog import COUNTS_PER_REV, GEAR_RATIO

G = 9.80665
ENCODER_CPR = COUNTS_PER_REV // int(GEAR_RATIO)  # 64, on the motor shaft
PWM_FULL = 4095
SUPPLY_V = 12.0  # the robots' H-bridge supply [V]
# Past this estimated pitch the pendulum cannot be caught (the SMC's region of attraction
# ends well before; Section 5.5 starts at 0.4363 rad): the firmware says "fallen" and stops
# the motors instead of spinning the wheels against the floor (TWR_FALLEN_RAD).
FALLEN_RAD = 0.9


@dataclass(frozen=True)
class DatasheetMotor:
    """Table B.1: the 12 V gearmotor's datasheet, speeds and torques at the output shaft."""

    voltage_v: float = SUPPLY_V
    no_load_speed_rpm: float = 350.0
    no_load_current_a: float = 0.3
    stall_current_a: float = 5.0
    stall_torque_nm: float = 0.7768
    resistance_ohm: float = 3.4
    inductance_h: float = 1.78e-3
    gear_ratio: float = GEAR_RATIO


@dataclass(frozen=True)
class IdentifiedMotor:
    """Appendix C's identified motor, output shaft: K_T (C.8), K_E (C.9), the friction of
    (C.12) and the inertia of (C.15) (wheel included)."""

    K_T: float = 0.1653      # [N·m/A]
    K_E: float = 0.2996      # [V·s/rad]
    B_M: float = 5.85e-4     # [N·m·s/rad]
    J_M: float = 1.032e-3    # [kg·m²]
    T_i: float = 0.03144     # [N·m]
    C_M: float = -8.295e-6   # [N·m·s²/rad²]


TABLE_B1 = DatasheetMotor()
APPENDIX_C = IdentifiedMotor()
