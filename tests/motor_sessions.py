"""Motor-rig recordings from the virtual rig, driven through a protocol, with the truth."""

from functools import lru_cache

import numpy as np
from twr.identify import data, protocol
from twr.sim_devices.device import Device
from twr.models.motor import MotorParams

from twr import link


@lru_cache(maxsize=None)
def record(seed: int, proto: str = "thesis", motor: MotorParams | None = None, decay: str = "slow"):
    d = Device("motor-rig", seed=seed, motor=motor, decay=decay)
    dec, rows = link.Decoder(), []
    for duty, hold in protocol.schedule(proto):
        d.receive(link.encode("set_duty", {"duty_left": duty, "duty_right": 0.0}))
        for _ in range(int(round(hold / 0.05))):
            d.receive(link.encode("ping", {"nonce": 1, "pc_t_us": 0}))  # the PC's heartbeat
            for _, frame in d.advance(0.05):
                for m in dec.feed(frame):
                    if m.name == "motor_sample":
                        f = m.fields
                        rows.append((m.t_us / 1e6, f["duty"], f["current"], f["count"], f["supply_v"]))
    a = np.array(rows)
    rec = data.Recording(a[:, 0] - a[0, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 1] * a[:, 4], 1920)
    return rec, d.motor_params


@lru_cache(maxsize=None)
def identified(seed: int, proto: str = "thesis", motor: MotorParams | None = None, decay: str = "slow"):
    """(identification with the default datasheet, true parameters) of :func:`record`."""
    from twr.identify import analysis
    from twr.identify.datasheet import Datasheet

    rec, truth = record(seed, proto, motor, decay)
    return analysis.identify(rec, Datasheet()), truth


def write_csv(path, rec, voltage=True):
    cols = [rec.t, rec.duty, rec.current, rec.count] + ([rec.voltage] if voltage else [])
    header = "t,duty,current,count" + (",voltage" if voltage else "")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.9g")
