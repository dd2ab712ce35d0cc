"""#30 item 5: a design's gains on N robots drawn within tolerances, on the simulated board."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import run_twr
from twr import design

pytestmark = pytest.mark.xdist_group("rig")  # the identification is cached on that worker


def test_monte_carlo_runs_the_gains_on_drawn_robots_and_says_what_the_failures_follow(tmp_path, params):
    from twr.design import montecarlo
    from twr.design.motor import load_motor
    from twr.models.motor import MotorParams
    from twr.models.pendulum import TwipParams

    out = tmp_path / "mc"
    r = run_twr("design", "twip", "--motor", params, "--out", out, "--monte-carlo", "24")
    assert r.returncode == 0, r.stderr
    (line,) = [x for x in r.stdout.splitlines() if x.startswith("Monte Carlo: ")]
    # every design is checked on the firmware's own loop on the simulated board too (#30 item 3)
    board = json.loads((out / "design.json").read_text())["on_the_board"]
    assert board["holds"] and board["error"] < 0.05 and board["seed"] == 0, board
    assert "On the simulated board (the firmware's loop, seed 0): holds" in r.stdout
    mc = json.loads((out / "monte_carlo.json").read_text())
    draws = mc["draws"]
    assert mc["runs"] == len(draws) == 24 and line.startswith(f"Monte Carlo: {mc['held']}/24 robots within ±10 %")
    factors = [d[f] for d in draws for f in montecarlo.ROBOT_FIELDS["twip"] + montecarlo.MOTOR_FIELDS]
    assert 0.9 <= min(factors) < 0.95 and 1.05 < max(factors) <= 1.1  # drawn across ±10 %
    errors = np.array([d["error"] for d in draws])
    assert mc["held"] == int((errors < 0.05).sum()) and mc["success_rate"] == mc["held"] / 24
    assert mc["worst"]["error"] == errors.max() and len({d["seed"] for d in draws}) == 24
    assert set(mc["correlations"]) == {*montecarlo.ROBOT_FIELDS["twip"], *montecarlo.MOTOR_FIELDS,
                                       "imu_pitch_error_rad"}
    assert "## Monte Carlo" in (out / "report.md").read_text() and "Monte Carlo" in (out / "report.html").read_text()
    # ground truth: the worst draw run again by hand, the board's own seeded generator: the same error
    w, m = mc["worst"], load_motor(params)
    nominal = MotorParams(K_T=m.K_T, K_E=m.K_E, R=m.R, B_M=m.B_M, J_M=m.J_M, T_c=m.T_i, C_M=0.0,
                          supply_v=m.supply_v)  # the supply the rig measured
    robot = design.robot_with_motor(TwipParams(), m, False)[0]
    true_robot = replace(robot, **{f: getattr(robot, f) * w[f] for f in montecarlo.ROBOT_FIELDS["twip"]})
    true_motor = nominal.with_(**{f: getattr(nominal, f) * w[f] for f in montecarlo.MOTOR_FIELDS})
    gains = json.loads((out / "gains.json").read_text())
    err, imu = montecarlo.run_one("twip", gains, robot, nominal, true_robot, true_motor, w["seed"])
    assert err == pytest.approx(w["error"], rel=1e-12) and imu == pytest.approx(w["imu_pitch_error_rad"])
    r = run_twr("design", "twip", "--motor", params, "--out", tmp_path / "bad", "--monte-carlo", "5",
                "--tolerance", "150")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "a tolerance in 0..100 %" in r.stderr
    assert not (tmp_path / "bad").exists()
