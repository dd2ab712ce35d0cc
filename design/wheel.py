"""The differential-drive robot's wheel-speed PID (``twr design wheel-pid``): pole
placement on the first-order speed model V = k_s·sgn ω + k_v·ω + k_a·ω' that the motor's
parameters give ((C.1)-(C.7): the one source of the plant, so an edited J_M or B_M moves
the design), in the Due's units (12-bit PWM counts per rad/s), and the closed-loop step
simulated with the duty's saturation.  params.json's feedforward fit of the same three
numbers is reported beside them, labelled, and flagged where it contradicts them."""

from __future__ import annotations

import math

import numpy as np

from twr.common.errors import UserError
from twr.models.constants import PWM_FULL

from .result import Design, gains_fields
from .motor import DriveMotor, feedforward_disagreements, motor_feedforward

INTEGRAL_POLE_FRACTION = 0.1


def design_wheel_pid(m: DriveMotor, bandwidth_hz: float = 4.0, period_s: float = 0.01,
                     wheel_load_kgm2: float = 0.0) -> Design:
    """PI(D) on the wheel speed by pole placement on the first-order model
    ω' = (V − k_s·sgn ω − k_v·ω)/k_a (k_a grown by the wheel's share of the robot's mass):
    the error's poles at −2π·bandwidth and a tenth of it (the integral, slow: the
    feedforward carries the steady state), the derivative term zero (a first-order plant
    needs none), in the Due's units (12-bit PWM counts per rad/s of error)."""
    if not (bandwidth_hz > 0 and math.isfinite(bandwidth_hz)):
        raise UserError(f"--bandwidth {bandwidth_hz}: give a positive frequency in Hz")
    if not (period_s > 0 and math.isfinite(period_s)):
        raise UserError(f"--period {period_s}: give a positive control period in seconds")
    # the plant from the motor's parameters, one source of truth; the feedforward block's
    # k_s, k_v, k_a (fitted to the same data) cross-check them and are reported beside them
    k_s, k_v, k_a_motor = motor_feedforward(m)
    source = "K_T, K_E, R, B_M, J_M, T_i of the motor (C.1-C.7)"
    fitted = {k: v for k, v in (("k_s", m.k_s), ("k_v", m.k_v), ("k_a", m.k_a)) if v is not None}
    k_a = k_a_motor + m.R * wheel_load_kgm2 / m.K_T
    wn = 2 * math.pi * bandwidth_hz
    nyquist_hz = 0.5 / period_s
    if bandwidth_hz <= k_v / k_a / (2 * math.pi):
        raise UserError(f"--bandwidth {bandwidth_hz:g} Hz is slower than the motor itself "
                        f"({k_v / k_a / (2 * math.pi):.2f} Hz open loop): raise it")
    if bandwidth_hz > nyquist_hz / 5:
        raise UserError(f"--bandwidth {bandwidth_hz:g} Hz is too close to the control rate "
                        f"({1 / period_s:g} Hz): keep it under {nyquist_hz / 5:g} Hz")
    # V = Kp·e + Ki·∫e on top of the feedforward, which carries the steady state: the error
    # obeys k_a·e'' + (k_v + Kp)·e' + Ki·e = 0.  Kp puts its fast pole at the bandwidth,
    # Ki a slow one at a tenth of it, for the drift the feedforward misses (an integral as
    # fast as the loop would overshoot a step by a third)
    slow = INTEGRAL_POLE_FRACTION * wn
    kp_v = k_a * (wn + slow) - k_v
    ki_v = k_a * wn * slow
    per_volt = PWM_FULL / m.supply_v  # PWM counts per volt
    gains = gains_fields("pid", kp=kp_v * per_volt, ki=ki_v * per_volt)
    step = simulate_wheel_step(m, k_s, k_v, k_a, kp_v, ki_v, period_s)
    warnings = feedforward_disagreements(m)
    if step["settling_s_2pct"] is None:
        warnings.append(f"the simulated step did not settle within {step['seconds']:g} s "
                        f"(duty saturated in {step['saturated_updates']} of {step['updates']} updates): "
                        "lower --bandwidth, or check the motor's J_M and B_M")
    elif step["saturated_updates"] > step["updates"] / 2:
        warnings.append(f"the duty saturated in {step['saturated_updates']} of {step['updates']} updates: "
                        "the motor cannot follow this bandwidth; lower --bandwidth")
    return Design("wheel-pid", {"model": {"k_s": k_s, "k_v": k_v, "k_a": k_a, "open_loop_pole_hz": k_v / k_a / (2 * math.pi),
                      "shaft": "output", "from": source, "motor_k_a": k_a_motor,
                      "params_json_feedforward": fitted},
            "warnings": warnings,
            "bandwidth_hz": bandwidth_hz, "period_s": period_s,
            "gains_volts": {"kp": kp_v, "ki": ki_v, "kd": 0.0, "units": "V per rad/s, V per rad"},
            "gains": gains, "units": "kp: 12-bit PWM counts (of 4095) per rad/s; ki: per rad; kd: per rad/s²",
            "feedforward": {"k_s_duty": k_s / m.supply_v, "k_v_duty": k_v / m.supply_v},
            "step": {k: v for k, v in step.items() if k not in ("t", "omega", "duty")},
            "wheel_load_kgm2": wheel_load_kgm2}, {"step": step})


def simulate_wheel_step(m: DriveMotor, k_s, k_v, k_a, kp_v, ki_v, period_s, target=None,
                        seconds: float | None = None) -> dict:
    """A step of the reference to 60 % of the no-load speed: the discrete PI at ``period_s``
    plus the feedforward, the duty saturated, on the first-order model, for ``seconds``
    (default: 1.5 s, or four time constants of the slow integral pole if longer)."""
    if seconds is None:
        slow = ki_v / (kp_v + k_v) if kp_v + k_v > 0 and ki_v > 0 else 1.0  # ≈ the slow pole [1/s]
        seconds = max(1.5, math.ceil(40.0 / slow) / 10)
    target = target if target is not None else 0.6 * (m.supply_v - k_s) / k_v
    h = 1e-4
    w, integ, t, v = 0.0, 0.0, 0.0, 0.0
    ts, ws, duty = [], [], []
    every = max(1, int(round(period_s / h)))
    sat = updates = 0
    for k in range(int(seconds / h) + 1):
        if k % every == 0:
            updates += 1
            e = target - w
            integ = max(-50.0, min(50.0, integ + e * period_s))
            v = k_s * (1 if target > 0 else -1) + k_v * target + kp_v * e + ki_v * integ
            if abs(v) > m.supply_v:
                sat += 1
            v = max(-m.supply_v, min(m.supply_v, v))
        drive = v - (k_s * math.copysign(1.0, w) if w != 0 else math.copysign(min(abs(v), k_s), v))
        w += h * (drive - k_v * w) / k_a
        t += h
        ts.append(t)
        ws.append(w)
        duty.append(v / m.supply_v)
    ws_a = np.array(ws)
    overshoot = max(0.0, (ws_a.max() - target) / target)
    outside = np.nonzero(np.abs(ws_a - target) > 0.02 * abs(target))[0]
    if not len(outside):
        settle: float | None = 0.0
    elif outside[-1] >= len(ws_a) - max(1, int(round(0.1 / h))):  # still outside at the end
        settle = None
    else:
        settle = float(ts[outside[-1]])
    return {"t": ts, "omega": ws, "duty": duty, "target_rad_s": target, "overshoot": overshoot,
            "settling_s_2pct": settle, "saturated_updates": sat, "updates": updates,
            "seconds": seconds}
