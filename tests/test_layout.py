"""Issue #21: one physics in models/, a cli/ that only parses, results that carry their
evidence.  The rules of the tree, read from the sources, and the objects they make one."""

import ast
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
LIBRARIES = ("common", "link", "models", "calibrate", "identify", "design", "reproduce", "sim_devices",
             "bringup")
LONG_FUNCTION = 80
LONG_MODULE = 400


def _library_sources():
    for folder in LIBRARIES:
        for path in sorted((ROOT / folder).rglob("*.py")):
            yield path.relative_to(ROOT).as_posix(), path.read_text()


def test_no_argparse_or_namespace_outside_the_cli():
    """Library functions take keyword arguments or small dataclasses: argparse, an
    ``args.`` attribute or a Namespace appear only under twr/ (the command)."""
    found = []
    for rel, src in _library_sources():
        for n, line in enumerate(src.splitlines(), 1):
            code = line.split("#", 1)[0]
            if re.search(r"\bimport argparse\b|\bargparse\.|\bNamespace\b|(?<![\w.])args\.\w", code):
                found.append(f"{rel}:{n}: {line.strip()}")
    assert not found, "\n".join(found)


def test_no_function_over_80_lines_and_no_library_module_over_400():
    """The libraries and the command alike (the command's parsers included)."""
    long = []
    command = [(p.relative_to(ROOT).as_posix(), p.read_text()) for p in sorted((ROOT / "twr").rglob("*.py"))]
    for rel, src in [*_library_sources(), *command]:
        lines = len(src.splitlines())
        if lines > LONG_MODULE and not rel.startswith("twr/"):
            long.append(f"{rel}: {lines} lines")
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > LONG_FUNCTION:
                    long.append(f"{rel}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)


def test_design_models_the_simulators_plant():
    """One pendulum: the design's robot, its linear model and its simulation's plant are
    the objects the simulator's twip is made of."""
    from twr import design
    from twr.models import pendulum
    from twr.sim_devices.device import Device

    assert design.twip_model is pendulum.twip_model
    assert design.TwipRobot is pendulum.TwipParams
    dev = Device("twip", seed=0, rates={})
    assert isinstance(dev.plant.p, design.TwipRobot)
    # the simulated board's plant (C) is (6.1): its Jacobian at the upright rest is (5.7)-(5.8)
    from twr.firmware._host import ffi, lib
    c = dev._s.twip
    a, b = ffi.new("double[16]"), ffi.new("double[4]")
    lib.twr_sim_twip_jacobian(ffi.addressof(c), [0.0] * 4, 0.0, a, b)
    lin = pendulum.twip_model(dev.plant.p)
    assert np.array(list(a)).reshape(4, 4) == pytest.approx(lin["A"], rel=1e-6, abs=1e-9)
    assert list(b) == pytest.approx(lin["B"], rel=1e-6)
    # the linearisation is the nonlinear plant's slope at the upright rest (the accelerations
    # of one step, not the Jacobian function)
    p, eps = pendulum.TABLE_5_1, 1e-6
    m = pendulum.twip_model(p)
    tilted = pendulum.Twip(p, x0=(0, 0, eps, 0))
    tilted.step_torque(0.0, 1e-9)
    assert tilted.theta_ddot / eps == pytest.approx(m["A"][3, 2], rel=1e-5)
    assert tilted.psi_ddot / eps == pytest.approx(m["A"][1, 2], rel=1e-5)
    pushed = pendulum.Twip(p, x0=(0, 0, 0, 0))
    pushed.step_torque(1e-3, 1e-9)
    assert (pushed.theta_ddot / 1e-3, pushed.psi_ddot / 1e-3) == pytest.approx((m["B"][3], m["B"][1]), rel=1e-6)


def test_design_simulation_and_the_virtual_twip_trace_the_same_trajectory():
    """``twr design twip``'s simulation against the simulated board's twip plant (C) stepped
    by hand as its firmware steps it (the law every 10 ms on the true state, the duty of
    models.laws), from the thesis's start, on a frictionless motor: the same numbers."""
    from twr import design
    from twr.models.laws import TwipSmc, torque_to_duty
    from twr.models.motor import MotorParams
    from twr.models.pendulum import SECTION_5_5_X0
    from twr.firmware._host import ffi, lib

    m = design.DriveMotor(K_T=0.1653, K_E=0.2996, R=3.4, B_M=0.0, J_M=1.032e-3, T_i=0.0, supply_v=12.0)
    robot = design.TwipRobot()
    delta = design.surface_from_poles(design.twip_model(robot), [-3, -4, -5])
    sim = design.simulate_twip(robot, m, design.smc_law(robot, delta, 5.0), seconds=2.0, x0=SECTION_5_5_X0)

    motor = MotorParams(K_T=0.1653, K_E=0.2996, R=3.4, B_M=0.0, J_M=1.032e-3, T_c=0.0, C_M=0.0)
    p = ffi.new("twr_sim_twip_t *", {"M_B": robot.M_B, "M_W": robot.M_W, "R": robot.R, "L": robot.L,
                                     "J_W": robot.J_W, "J_P": robot.J_P, "g": robot.gravity_mps2,
                                     "x": list(SECTION_5_5_X0)})
    motors = ffi.new("twr_sim_motor_t[2]")
    for m in motors:
        for k in ("K_T", "K_E", "R", "L", "B_M", "J_M", "T_c", "C_M", "supply_v"):
            setattr(m.p, k, getattr(motor, k))
        m.theta = SECTION_5_5_X0[0] - SECTION_5_5_X0[2]
    law = TwipSmc(robot, *delta, rho=5.0)
    states, duty = [], 0.0
    for k in range(2001):
        x = list(p.x)
        if k % 10 == 0:
            duty = torque_to_duty(law(np.array(x))[0], x[1] - x[3], motor)
        states.append(x)
        lib.twr_sim_twip_step(p, motors, [duty, duty], 1e-3)
    # the same equations, in C and in numpy: equal to the last bits of double precision
    assert np.allclose(np.array(sim["x"]), np.array(states), rtol=1e-9, atol=1e-12)
    assert abs(states[-1][2]) < 0.05 < abs(states[0][2])  # and it balanced


@pytest.mark.xdist_group("rig")
def test_params_json_is_versioned_and_its_loader_names_the_bad_field(params, tmp_path):
    from twr.common.errors import UserError
    from twr.design import load_motor
    from twr.identify import Identification

    doc = json.loads(params.read_text())
    assert doc["version"] == 2
    res = Identification.load(params)
    assert res.value("J_M") == doc["J_M"]["value"] and res.resistance_ohm == doc["methods"]["drive"]["R_ohm"]
    old = tmp_path / "v1.json"  # a params.json of an earlier twr: no version key
    old.write_text(json.dumps({k: v for k, v in doc.items() if k != "version"}))
    assert load_motor(old) == load_motor(params)
    for change, field in (({"J_M": {"value": "big"}}, "J_M.value"), ({"K_E": None}, "K_E is missing"),
                          ({"version": 3}, "version 3"), ({"B_M": {**doc["B_M"], "shaft": "wheel"}}, "B_M.shaft")):
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({**doc, **change}))
        with pytest.raises(UserError, match=re.escape(field)):
            load_motor(bad)


@pytest.mark.xdist_group("rig")
def test_design_json_round_trips_with_its_evidence(params, tmp_path):
    from twr import design
    from twr.common.errors import UserError
    from twr.design.result import Design

    d = design.design_wheel_pid(design.load_motor(params), 4.0, 0.01)
    assert len(d.traces["step"]["omega"]) > 1000 and "_traces" not in d  # the evidence rides along
    path = tmp_path / "design.json"
    path.write_text(d.to_json())
    back = Design.load(path)
    assert back.kind == "wheel-pid" and back.gains == d.gains and back["model"] == json.loads(d.to_json())["model"]
    path.write_text(json.dumps({**json.loads(d.to_json()), "gains": {"controller": "bang-bang"}}))
    with pytest.raises(UserError, match="gains.controller 'bang-bang'"):
        Design.load(path)


def test_a_sim_url_gets_the_range_checks_twr_sim_does(twr, tmp_path):
    """Before, sim:twip?slope=45 ran a robot on a 45° slope twr sim refuses."""
    from twr.sim_devices.config import SimConfig

    r = twr("log", "sim:twip?slope=45", "--out", tmp_path / "x.mcap", "--duration", "1")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and not (tmp_path / "x.mcap").exists()
    assert "slope=45.0: an inclination in degrees; give a value in -30..30" in r.stderr
    r = twr("sim", "twip", "--slope", "45", "--no-port", "--duration", "1")
    assert r.returncode == 2 and "--slope 45: an inclination in degrees" in r.stderr
    assert SimConfig.from_query("twip", {"seed": "3", "slope": "5", "fast": "1"}) == \
        SimConfig("twip", seed=3, slope_deg=5.0, fast=True)
    assert math.isclose(SimConfig.from_query("twip", {"slope": "5"}).device(rates={}).plant.p.slope_rad,
                        math.radians(5))


def test_every_command_answers_help_and_python_m_twr_runs(twr):
    """Each command module of twr/cli imports and parses (what an install has to get right:
    the folders mapped under twr), in process; ``python -m twr`` in a child."""
    import contextlib
    import io

    from twr.cli import COMMANDS, main

    for name in COMMANDS:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main([name, "--help"]) == 0, name
        assert out.getvalue().startswith(f"usage: twr {name}"), name
    r = twr("--version", process=True)
    assert r.returncode == 0 and r.stdout.startswith("twr ") and "protocol" in r.stdout
