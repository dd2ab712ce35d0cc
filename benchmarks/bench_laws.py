"""Cost of one control-law call from Python: the firmware's C (``twr.models.laws``, through
cffi) beside the same equation written in Python (the peer: what the laws were before #22).

    python benchmarks/bench_laws.py

Prints µs per call (best of 5 runs of 20,000 calls) for the pendulum's SMC (5.29) and the
twmr's tracking SMC (4.41).
"""

from __future__ import annotations

import math
import timeit

import numpy as np

from twr.models import laws
from twr.models.drive import TwmrParams
from twr.models.pendulum import TABLE_5_1


def twip_smc_python(n, x, d1=6.9, d2=2.2, d3=13.7, rho=5.0, eps=0.05):
    n1, n2, n3, n4 = n
    det = n1 * n4 - n2 * n2
    c = (n1 + n2) / (n2 + n4)
    b2 = -(n2 + n4) / det
    w2 = x[1] + c * x[3]
    sigma = d1 * x[0] + d2 * w2 + d3 * x[2] + x[3]
    beta = abs(x[3]) / 40 + 7 / 200 * math.sin(x[3]) ** 2
    gamma = 217.6284 * (11 / 200 * abs(x[1]) + 6 / 125 * math.sin(x[1]) ** 2) + 5.0
    gain = abs(b2) * beta + (abs(d2) + 1) * gamma + rho
    inner = d1 * w2 + (n3 * n4 / det + n3 / (n2 + n4) * d2) * x[2] + (d3 - c * d1) * x[3] \
        + gain * sigma / (abs(sigma) + eps)
    return -inner / b2, sigma


def twmr_smc_python(q, q_d, v_d, w_d, p):
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = q_d[0] - q[0], q_d[1] - q[1]
    th = math.atan2(math.sin(q_d[2] - q[2]), math.cos(q_d[2] - q[2]))
    xe, ye = c * dx + s * dy, -s * dx + c * dy
    k = p.K2 / (1 + ye * ye)
    sigma = np.array([xe, p.K1 * th + p.K2 * math.atan(ye)])
    lam = np.array([[-1, ye], [0, -(p.K1 + k * xe)]])
    a = q_d[2] - th
    xi = np.array([[-math.cos(a), -math.sin(a), 0], [k * math.sin(a), -k * math.cos(a), -p.K1]])
    varpi = 0.8 * math.sqrt(xe * xe + ye * ye + th * th) + 0.5 * abs(v_d * w_d)
    gain = np.linalg.norm(lam, 2) * varpi + np.linalg.norm(xi, 2) * 0.1 * math.sin(th) ** 2 + p.rho
    drift = np.array([v_d * math.cos(th), k * v_d * math.sin(th) + p.K1 * w_d])
    return -np.linalg.solve(lam, drift + gain * sigma / (np.linalg.norm(sigma) + p.delta))


def best_us(fn, n=20_000) -> float:
    return min(timeit.repeat(fn, number=n, repeat=5)) / n * 1e6


def main() -> None:
    x = np.array([0.1, 0.2, 0.3, 0.4])
    smc = laws.TwipSmc(TABLE_5_1)
    p = TwmrParams()
    q, q_d = np.array([0.0, 0.0, 0.1]), np.array([0.1, 0.1, 0.2])
    rows = [("twip SMC (5.29)", best_us(lambda: smc(x)), best_us(lambda: twip_smc_python(TABLE_5_1.n, x))),
            ("twmr SMC (4.41)", best_us(lambda: laws.twmr_smc(q, q_d, 0.2, 0.3, p)),
             best_us(lambda: twmr_smc_python(q, q_d, 0.2, 0.3, p)))]
    print(f"{'law':18} {'C via cffi [µs]':>16} {'Python [µs]':>12} {'ratio':>6}")
    for name, c, py in rows:
        print(f"{name:18} {c:16.2f} {py:12.2f} {py / c:6.2f}")


if __name__ == "__main__":
    main()
