"""From identified parameters to the gains a firmware takes (``twr design``).

* :mod:`~twr.design.twip` — the pendulum's sliding surface and law (5.29)/(5.41) from
  reduced-order poles, an LQR beside it, both simulated on the simulator's plant.
* :mod:`~twr.design.wheel` — the differential-drive robot's wheel-speed PID by pole
  placement on the identified motor.
* :mod:`~twr.design.motor` — what a design reads of ``params.json`` and checks in it.
* :mod:`~twr.design.report` — the reports; :mod:`~twr.design.upload` — sending gains to a
  robot and judging the run.
"""

from .motor import (
    FEEDFORWARD_TOLERANCE,
    DriveMotor,
    feedforward_disagreements,
    load_motor,
    motor_feedforward,
    motor_limit_torque,
)
from .twip import (
    DEFAULT_POLES,
    THESIS_DELTA,
    THESIS_RHO,
    TwipRobot,
    design_twip,
    load_robot,
    load_robot_fields,
    reconcile_5_34,
    robot_with_motor,
    simulate_twip,
    smc_law,
    surface_from_poles,
    thesis_poles,
    twip_failure,
    twip_model,
)
from .wheel import design_wheel_pid, simulate_wheel_step

__all__ = [
    "DEFAULT_POLES", "FEEDFORWARD_TOLERANCE", "THESIS_DELTA", "THESIS_RHO", "DriveMotor", "TwipRobot",
    "design_twip", "design_wheel_pid", "feedforward_disagreements", "load_motor", "load_robot",
    "load_robot_fields", "motor_feedforward", "motor_limit_torque", "reconcile_5_34", "robot_with_motor",
    "simulate_twip", "simulate_wheel_step", "smc_law", "surface_from_poles", "thesis_poles",
    "twip_failure", "twip_model",
]
