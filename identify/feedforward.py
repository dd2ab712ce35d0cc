"""Feedforward constants of the drive, as WPILib SysId gives them.

    V = k_s·sgn(ω) + k_v·ω + k_a·α          (output shaft: ω [rad/s], α [rad/s²])

* quasi-static fit: k_s, k_v by least squares on the steady segments (α = 0), with their
  covariance, r² and RMSE of the voltage;
* dynamic fit: k_a per acceleration stage (a step from rest), the first-order model's
  angle θ(t) = θ0 + ω∞·(t − τ(1 − e^(−t/τ))), ω∞ = (V − k_s)/k_v, τ = k_a/k_v, fitted to
  the encoder angle (as SysId fits its dynamic tests) with the step's instant within its
  sample; mean ± standard error over the stages, r² and RMSE of the speed it predicts.

From the motor's parameters the same constants are k_s = T_i·R/K_T, k_v = K_E + R·B_M/K_T,
k_a = R·J_M/K_T (the inductance, L/R ≈ 0.5 ms, neglected), which the tests check.
Duty units divide by the supply voltage: the value a firmware adds to its PWM command.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .data import ACCEL_WINDOW_S, Recording
from .fit import SteadyPoints, central_difference

UNITS = {"k_s": "V", "k_v": "V·s/rad", "k_a": "V·s²/rad"}  # k_c [V·s²/rad²] when fitted


def supply_voltage(rec: Recording, datasheet_v: float) -> tuple[float, str]:
    """The bridge's supply [V]: from the data's voltage column where it has one."""
    if rec.voltage is not None:
        on = np.abs(rec.duty) > 0.05
        if on.any():
            return float(np.median(rec.voltage[on] / rec.duty[on])), "the data's voltage column"
    return float(datasheet_v), "the datasheet's voltage"


SUBSTEP_S = 5e-4


def _stage_angle(t, t_step, v, ks, kv, ka, kc=0.0):
    """θ − θ0 of the model after a step to ``v`` from rest at ``t_step``.  Without ``kc``
    the closed form; with it ω(t) solves k_a·ω' = (|v| − k_s) − k_v·ω − k_c·ω² exactly
    (a Riccati equation: ω = r₁(1 − E)/(1 − (r₁/r₂)E), E = exp(−√D·t/k_a)), and θ is its
    integral on a 0.5 ms grid."""
    if abs(v) <= ks:
        return np.zeros_like(t)
    s = np.clip(t - t_step, 0.0, None)
    drive = abs(v) - ks
    if kc == 0.0:
        w_inf = drive / kv
        tau = ka / kv
        return math.copysign(1.0, v) * w_inf * (s - tau * (1.0 - np.exp(-s / tau)))
    disc = kv * kv + 4.0 * kc * drive
    if disc <= 0:  # no steady speed (a runaway law): fall back to the linear model
        return _stage_angle(t, t_step, v, ks, kv, ka)
    root = math.sqrt(disc)
    r1 = 2.0 * drive / (kv + root)          # the steady speed
    ratio = -2.0 * kc * r1 / (kv + root)    # r1 / r2
    grid = np.arange(0.0, s[-1] + 2 * SUBSTEP_S, SUBSTEP_S)
    e = np.exp(-root * grid / ka)
    w = r1 * (1.0 - e) / (1.0 - ratio * e)
    th = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * SUBSTEP_S)])
    return math.copysign(1.0, v) * np.interp(s, grid, th)


def fit_feedforward(rec: Recording, pts: SteadyPoints, stages: list[int], supply_v: float,
                    supply_source: str, quadratic: bool = False) -> dict:
    """``quadratic``: the friction law has a C_M·ω² term (the BIC chose it); the fits then
    carry k_c·ω·|ω| too, so that its curvature does not bias k_s and k_v."""
    # ---- quasi-static: V = k_s sgn(ω) + k_v ω (+ k_c ω|ω|)
    cols = [np.sign(pts.omega), pts.omega] + ([pts.omega * np.abs(pts.omega)] if quadratic else [])
    X = np.column_stack(cols)
    y = pts.voltage
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ beta
    dof = max(len(y) - X.shape[1], 1)
    cov = np.linalg.inv(X.T @ X) * float(res @ res) / dof
    ks, kv = float(beta[0]), float(beta[1])
    kc = float(beta[2]) if quadratic else 0.0
    qs_r2 = 1.0 - float(res @ res) / float(((y - y.mean()) ** 2).sum())
    # ---- dynamic: k_a per acceleration stage from the encoder angle
    n = int(round(ACCEL_WINDOW_S / rec.dt))
    ka_guess = 0.07 * kv  # τ ≈ 70 ms: a small geared DC motor
    per_stage, measured, predicted, rms, step_v = [], [], [], [], []
    for k in stages:
        sl = slice(k - 1, k + n)
        t, th = rec.t[sl], rec.angle[sl] - rec.angle[k - 1]
        v = float(rec.voltage[k]) if rec.voltage is not None else float(rec.duty[k]) * supply_v
        if abs(v) <= ks:
            continue

        def residual(p, t=t, th=th, v=v):
            ka, frac = p
            t_step = t[0] + frac * (t[1] - t[0])
            return (_stage_angle(t, t_step, v, ks, kv, ka, kc) - th) / (2 * math.pi / rec.cpr)

        sol = least_squares(residual, [ka_guess, 0.5], bounds=([ka_guess / 20, 0.0], [ka_guess * 20, 1.0]),
                            x_scale=[ka_guess, 0.3])
        ka = float(sol.x[0])
        per_stage.append(ka)
        t_step = t[0] + sol.x[1] * (t[1] - t[0])
        model = _stage_angle(t, t_step, v, ks, kv, ka, kc)
        step_v.append(v)
        measured.append(central_difference(th, t))
        predicted.append(central_difference(model, t))
        rms.append(float(np.sqrt(np.mean(sol.fun ** 2))))
    if not per_stage:
        return {"note": "no acceleration stage above k_s: k_a cannot be fitted"}
    ka_all = np.array(per_stage)
    ka = float(ka_all.mean())
    ka_std = float(ka_all.std(ddof=1) / math.sqrt(len(ka_all))) if len(ka_all) > 1 else None
    m, p = np.concatenate(measured), np.concatenate(predicted)
    dyn_r2 = 1.0 - float(((m - p) ** 2).sum()) / float(((m - m.mean()) ** 2).sum())

    def entry(value, std, unit):
        return {"value": value, "std": std, "unit": unit}

    out = {
        "model": "V = k_s·sgn(ω) + k_v·ω + k_a·α" + (" + k_c·ω·|ω|" if quadratic else "")
                 + ", ω and α of the output shaft",
        "shaft": "output",
        "supply_v": supply_v, "supply_from": supply_source,
        "k_s": entry(ks, float(math.sqrt(cov[0, 0])), UNITS["k_s"]),
        "k_v": entry(kv, float(math.sqrt(cov[1, 1])), UNITS["k_v"]),
        "k_a": entry(ka, ka_std, UNITS["k_a"]),
        "duty": {"k_s": ks / supply_v, "k_v": kv / supply_v, "k_a": ka / supply_v,
                 "units": {"k_s": "duty", "k_v": "duty·s/rad", "k_a": "duty·s²/rad"}},
        "quasi_static": {"r2": qs_r2, "rmse_v": float(np.sqrt(np.mean(res ** 2))), "points": len(y)},
        "dynamic": {"r2": dyn_r2, "rmse_rad_s": float(np.sqrt(np.mean((m - p) ** 2))),
                    "stages": len(per_stage), "angle_rms_counts": float(np.mean(rms)),
                    "k_a_per_stage": per_stage},
        "evidence": {"measured": measured, "predicted": predicted, "dt": rec.dt, "step_v": step_v},
    }
    if quadratic:
        out["k_c"] = entry(kc, float(math.sqrt(cov[2, 2])), "V·s²/rad²")
        out["duty"]["k_c"] = kc / supply_v
        out["duty"]["units"]["k_c"] = "duty·s²/rad²"
    return out
