"""docs/twip-limit-cycle.png: the virtual pendulum under its firmware, with and without the
friction feed-forward, and what the thesis's simulation assumes (no motor friction).

    python docs/limit_cycle.py        # writes docs/twip-limit-cycle.png, prints the figures
"""

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from twr.sim_devices.device import Device  # noqa: E402
from twr.models.motor import MotorParams  # noqa: E402


def pitch(seed: int, feedforward: bool, motor: MotorParams | None = None) -> np.ndarray:
    dev = Device("twip", seed=seed, rates={}, motor=motor)
    dev.friction_feedforward = feedforward
    out = []
    for _ in range(1000):
        dev.advance(0.01)
        out.append(dev.plant.x[2])
    return np.array(out)


def main() -> None:
    t = np.arange(1, 1001) * 0.01
    runs = {"firmware with friction feed-forward (twr sim)": pitch(1, True),
            "firmware without it": pitch(1, False),
            "motors without Coulomb friction (the thesis's simulation)": pitch(1, False, MotorParams(T_c=0.0))}
    fig, ax = plt.subplots(figsize=(8.5, 3.2))
    for (label, p), style in zip(runs.items(), ("C0-", "C3-", "k:")):
        after = p[t >= 3.0]
        print(f"{label}: peak from 3 s {np.abs(after).max():.4f} rad, RMS 3-10 s {np.sqrt(np.mean(after ** 2)):.4f} rad")
        ax.plot(t, p, style, lw=1.0, label=label)
    ax.set_ylim(-0.12, 0.12)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pitch x3 [rad]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("virtual twip from x0 = [0.02, 0, 0.4363, 0], seed 1 (Coulomb friction 0.028 N·m per motor)",
                 fontsize=9)
    fig.tight_layout()
    out = Path(__file__).with_name("twip-limit-cycle.png")
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == "__main__":
    main()
