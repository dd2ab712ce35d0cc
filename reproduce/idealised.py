"""The thesis's own simulations, run beside each firmware run: what its equations give
with perfect actuators and the true state, so the report can tell them from what the
firmware on the virtual hardware gives.

* Chapter 4: the kinematic model (4.4) under the laws as commanded (no wheels, no motors);
* Chapter 5: the linear model (5.34) under the law in the form (5.41), once with the printed
  numbers of both and once with both recomputed from Table 5.1;
* Chapter 6: the nonlinear model (6.1) under the SOFC (6.59) on the printed (6.53), without
  disturbances and with the thesis's own τ_M = 0.6·x2 + 0.3·sgn(y1), τ_W = 0.1·x2 +
  0.2·sgn(y2) of Section 6.3 (a named variant: they exceed the bounds (6.54)–(6.55)).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np

H = 1e-3  # integration step of the idealised simulations [s]


def twmr_ideal(traj: str, seconds: float) -> dict:
    """law -> the kinematic simulation's arrays (``simulate_kinematic``)."""
    from twr.models.drive import TwmrParams, simulate_kinematic
    from twr.models.laws import twmr_pid, twmr_smc

    integral = [np.zeros(3)]

    def pid(q, q_d, v_d, w_d):
        u, qe, integral[0] = twmr_pid(q, q_d, v_d, w_d, 0.01, integral[0])
        return u, qe, (0.0, 0.0)

    return {"smc": simulate_kinematic(traj, partial(twmr_smc, p=TwmrParams()), seconds),
            "pid": simulate_kinematic(traj, pid, seconds)}


def _law_5_41(c: dict, c_regular: float, delta, eps: float):
    """x -> u of (5.41) with coefficients ``c`` (scale, omega2…4, beta_gain, gamma_gain, rho),
    the regular form's ω2 = x2 + c_regular·x4 (5.12) and the boundary layer ``eps`` on σ (5.18)."""
    d1, d2, d3 = delta

    def law(x):
        w1, w2, w3, w4 = x[0], x[1] + c_regular * x[3], x[2], x[3]
        s = d1 * w1 + d2 * w2 + d3 * w3 + w4
        beta = abs(x[3]) / 40 + 7 / 200 * math.sin(x[3]) ** 2                        # (5.35)
        gamma = 217.6284 * (11 / 200 * abs(x[1]) + 6 / 125 * math.sin(x[1]) ** 2)
        gain = c["beta_gain"] * beta + c["gamma_gain"] * gamma + c["rho"]
        return c["scale"] * (c["omega2"] * w2 + c["omega3"] * w3 + c["omega4"] * w4 + gain * s / (abs(s) + eps))
    return law


def balance_ideal(seconds: float) -> dict:
    """variant -> (t, pitch, u) of the linear model (5.34) under (5.41) from Section 5.5's x0."""
    import scipy.linalg

    from twr.models.laws import PRINTED_5_34, PRINTED_5_41, SECTION_5_5_DELTA, SECTION_5_5_RHO, law_5_41
    from twr.models.pendulum import SECTION_5_5_X0, TABLE_5_1, twip_model

    model = twip_model(TABLE_5_1)
    printed_A = np.array([[0, 1, 0, 0], [0, 0, PRINTED_5_34["A23"], 0], [0, 0, 0, 1], [0, 0, PRINTED_5_34["A43"], 0]])
    printed_B = np.array([0, PRINTED_5_34["B2"], 0, PRINTED_5_34["B4"]])
    variants = {"printed (5.34), (5.41)": (printed_A, printed_B, PRINTED_5_41, 0.7686),
                "Table 5.1 recomputed": (model["A"], model["B"],
                                         law_5_41(model, SECTION_5_5_DELTA, SECTION_5_5_RHO), model["c"])}
    out = {}
    for name, (A, B, coeffs, c) in variants.items():  # c: (n1 + n2)/(n2 + n4), 0.7686 in (5.41)
        law = _law_5_41(coeffs, c, SECTION_5_5_DELTA, 0.05)
        big = scipy.linalg.expm(np.block([[A, B[:, None]], [np.zeros((1, 5))]]) * H)  # zero-order hold
        Ad, Bd = big[:4, :4], big[:4, 4]
        x = np.array(SECTION_5_5_X0, float)
        n = int(round(seconds / H)) + 1
        t, pitch, torque = np.arange(n) * H, np.zeros(n), np.zeros(n)
        for k in range(n):
            u = law(x)
            pitch[k], torque[k] = x[2], u
            x = Ad @ x + Bd * u
        out[name] = {"t": t, "pitch": pitch, "u": torque}
    return out


def slope_ideal(seconds: float) -> dict:
    """variant -> (t, pitch, u) of (6.1) on 5° under the SOFC on (6.53), torque applied as commanded."""
    from dataclasses import replace

    from twr.models.laws import TwipSofc
    from twr.models.pendulum import TABLE_6_1, Twip

    p = replace(TABLE_6_1, slope_rad=math.radians(5.0))
    law = TwipSofc()

    def thesis_tau(x):  # Section 6.3's τ_M, τ_W in the state x = [Ψ_W, Ψ̇_W, θ_p, θ̇_p]
        return 0.6 * x[2] + 0.3 * np.sign(x[0]), 0.1 * x[2] + 0.2 * np.sign(x[2])

    out = {}
    for name, tau in (("nominal", lambda x: (0.0, 0.0)), ("thesis's τ_M, τ_W", thesis_tau)):
        plant = Twip(p, x0=(0.2, 0.0, 0.3142, 0.0))
        n = int(round(seconds / H)) + 1
        t, pitch, torque = np.arange(n) * H, np.zeros(n), np.zeros(n)
        for k in range(n):
            x = plant.x
            u = law(np.array([x[0], x[2], x[3]]))[0]
            tau_m, plant.tau_w = tau(x)
            pitch[k], torque[k] = x[2], u
            plant.step_torque(u + tau_m, H)
        out[name] = {"t": t, "pitch": pitch, "u": torque}
    return out
