"""Running a virtual device as ``twr log`` would record it, and the thesis's own simulation."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

CHUNK_S = 0.02  # device time per step of the run loop: the truth is read at each one (50 Hz)
RATES = {"twmr": {"twmr_pose": 50, "encoders": 20, "motor": 20, "attitude": 10, "heartbeat": 1,
                  "device_stats": 1, "imu_raw": 20},
         "twip": {"twip_state": 100, "attitude": 20, "encoders": 20, "motor": 50, "system": 10,
                  "heartbeat": 1, "device_stats": 1, "imu_raw": 20}}  # imu_raw: the signals' liveness

Series = dict[str, dict[str, np.ndarray]]  # message -> {"t": device s, field: values}


def run_logged(kind: str, seconds: float, log_path: Path, seed: int, **device) -> Series:
    """Run a virtual ``kind`` for ``seconds`` of device time, log its stream to
    ``log_path`` (MCAP, as ``twr log`` writes it) and return what it streamed: per
    message, time [s] from the experiment's start (the device's clock less the 0.5 s it stands
    still at power-up while its firmware measures the gyro's zero) and each numeric field;
    ``truth`` the simulated board's true state
    (:meth:`~twr.sim_devices.device.Device.true_state`), also logged on ``/<robot>/truth``."""
    from twr.common.errors import UserError
    from twr.link.decoder import Decoder
    from twr.link.mcaplog import McapLog
    from twr.models.liveness import Liveness
    from twr.sim_devices.device import BOOT_STILL_S, Device

    watch = Liveness()
    dev = Device(kind, seed=seed, rates=dict(RATES[kind]), **device)
    seconds += BOOT_STILL_S  # the still period, then the experiment's seconds
    dec = Decoder()
    rows: dict[str, list] = {}
    t0_ns = time.time_ns()
    log = McapLog(log_path, kind, {"source": f"twr reproduce: virtual {kind}", "seed": seed, **device})
    try:
        for _ in range(round(seconds / CHUNK_S)):
            data = b"".join(frame for _, frame in dev.advance(CHUNK_S))
            now_ns = t0_ns + int(dev.t * 1e9)
            log.raw(data, now_ns)
            for m in dec.feed(data):
                watch.feed(m.name, m.fields)
                log.add(m, m.t_us, now_ns, t0_ns + m.t_us * 1000)
                rows.setdefault(m.name, []).append((m.t_us / 1e6, m.fields))
            true = dev.truth_sample()
            t_us = true.device_us
            log.sample(true, t_us, now_ns, t0_ns + t_us * 1000)
            rows.setdefault("truth", []).append((t_us / 1e6, true.fields))
            log.tick(now_ns)
        log.stats(dec.stats, now_ns)
    finally:
        log.close()
    from twr.link.faults import fault_line

    for name in ("hello", "device_stats"):
        for _, fields in rows.get(name, []):
            line = fault_line(fields)
            if line is not None:
                raise UserError(f"the virtual {kind}: {line}; no numbers from a faulted robot")
    dead = watch.dead()
    if dead:  # the experiment's numbers would rest on a dead sensor's readings
        raise UserError(f"the virtual {kind}'s signals are not alive: {'; '.join(dead)}")
    out: Series = {}
    for name, items in rows.items():  # t = 0 where the experiment starts: the robot let go after its still period
        keys = [k for k, v in items[0][1].items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
        out[name] = {"t": np.array([t for t, _ in items]) - BOOT_STILL_S,
                     **{k: np.array([f[k] for _, f in items], float) for k in keys}}
    return out


def thesis_simulation(seconds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, pitch, duty) of Section 5.5.1's simulation: the model (5.1) under the SMC fed the
    true state, through motors without Coulomb friction."""
    from twr.models.laws import TwipSmc, on_true_state
    from twr.models.motor import MotorParams
    from twr.models.pendulum import SECTION_5_5_X0, Twip

    plant = Twip(motor=MotorParams(T_c=0.0), x0=SECTION_5_5_X0)
    smc = TwipSmc(plant.p)
    t, pitch, duty = [], [], []
    for k, _, d in on_true_state(plant, lambda x: smc(x)[0], round(seconds / 1e-3)):
        if k % 10 == 0:  # what the 10 ms control task saw and sent
            t.append(k * 1e-3)
            pitch.append(plant.x[2])
            duty.append(d)
    return np.array(t), np.array(pitch), np.array(duty)
