"""The simulated board seen from Python: views on its C state (:class:`SimPlant`), filling
its configuration (:func:`set_fields`), and the firmwares that print instead of speaking twr
(:func:`print_line`: plotter, Teleplot, JSON lines), rendered from the frames it sent."""

from __future__ import annotations

import json

import numpy as np

from twr.firmware._host import ffi, lib

PLOTTER_MESSAGE = {"twip": "twip_state", "twmr": "twmr_pose", "motor-rig": "motor_sample"}


def set_fields(c, **fields) -> None:
    """Fill a C struct's fields (arrays from sequences)."""
    for k, v in fields.items():
        if isinstance(v, (tuple, list, np.ndarray)):
            getattr(c, k)[0:len(v)] = [float(x) for x in v]
        else:
            setattr(c, k, v)


class SimPlant:
    """The simulated board's robot, as views on its C state: ``x`` (the pendulum's [Ψ_W,
    Ψ̇_W, θ_p, θ̇_p], writable: a test may knock it over), ``q``, ``v``, ``w`` (the twmr's
    posture and speeds), ``p`` (the parameters it was built from), ``motors``."""

    def __init__(self, s, p) -> None:
        self._s, self.p = s, p
        self.x = np.frombuffer(ffi.buffer(s.twip.x), float)
        self.q = np.frombuffer(ffi.buffer(s.twmr.q), float)
        self.motors = [s.motor[0], s.motor[1]]

    v = property(lambda self: self._s.twmr.v)
    w = property(lambda self: self._s.twmr.w)
    motor = property(lambda self: self._s.motor[0])

    def stand_up(self) -> None:
        lib.twr_sim_stand_up(self._s)



def print_line(dialect: str, kind: str, name: str, fields: dict, t_us: int) -> bytes | None:
    """What a firmware that prints (``--dialect plotter|teleplot|jsonl``) prints for one of
    its messages, or None: it answers no command, and prints its key message (plotter), every
    number as a Teleplot variable, or each message as a JSON line."""
    if name in ("ack", "pong", "device_stats"):
        return None
    t_ms = int(round(t_us / 1000))
    if name == "hello":  # a boot banner: console text to Teleplot
        return f"{kind} firmware {fields['firmware']} booted\r\n".encode() if dialect == "teleplot" else None
    nums = {k: v for k, v in fields.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    if dialect == "plotter":
        if name != PLOTTER_MESSAGE[kind]:
            return None
        line = " ".join([f"t_ms:{t_ms}"] + [f"{k}:{v:.6g}" for k, v in nums.items()])
    elif dialect == "teleplot":
        line = "\r\n".join(f">{name}.{k}:{t_ms}:{v:.6g}" for k, v in nums.items())
    else:
        line = json.dumps({"msg": name, "t_ms": t_ms, **fields}, separators=(",", ":"))
    return (line + "\r\n").encode()
