"""A dead sensor gets no verdict (#29 item 5): the tools that judge a robot check that the
signals under the verdict are alive (the accelerometer near 1 g and moving, the gyroscope
moving, the encoders and currents answering the duty) and say which one is dead.  The
virtual robots' `fault=` makes the sensor dead as a real one is: the firmware runs on what
it reads (a dead MPU9250's zeros make its attitude perfectly level)."""


import pytest

from conftest import run_twr


def _no_verdict(res, *words):
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert all(w in err[-1] for w in words), err[-1]
    assert "balanced" not in res.stdout and "tracks" not in res.stdout


def test_design_upload_names_a_dead_imu_instead_of_balanced(tmp_path, thesis_gains):
    gains = thesis_gains
    res = run_twr("design", "upload", gains, "sim:twip?hold=1&fast=1&fault=imu", "--log", tmp_path / "u.mcap")
    _no_verdict(res, "no verdict", "the IMU's counts never changed", "stuck at 0, 0, 0")
    res = run_twr("design", "upload", gains, "sim:twip?hold=1&fast=1", "--log", tmp_path / "ok.mcap")
    assert res.returncode == 0, res.stderr
    line = res.stdout.strip().splitlines()[-1]
    assert line.startswith("balanced:") and "judged on twip_state.x3" in line and "accelerometer (mean |a|" in line


def test_calibrate_live_takes_no_pose_from_a_dead_imu(tmp_path):
    res = run_twr("calibrate", "live", "sim:twip?fast=1&fault=imu", "--out", tmp_path / "c.json", timeout=120)
    _no_verdict(res, "no pose taken", "the IMU is not alive", "stuck at 0, 0, 0")
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("fault, words", [("encoder", "the encoder's count did not change"),
                                          ("current", "the current sensor read at most 0.0 mA")])
def test_identify_run_stops_on_a_dead_rig_sensor(tmp_path, fault, words):
    res = run_twr("identify", "run", f"sim:motor-rig?fast=1&fault={fault}", "--protocol", "quick",
                  "--out", tmp_path / "r")
    _no_verdict(res, "a signal it fits is dead", words, "while its motor was driven")
    assert not (tmp_path / "r" / "params.json").exists()


def test_reproduce_refuses_numbers_from_a_dead_sensor(tmp_path):
    from twr.common.errors import UserError
    from twr.reproduce.run import run_logged

    with pytest.raises(UserError, match="the virtual twip's signals are not alive: the IMU's counts never changed"):
        run_logged("twip", 1.0, tmp_path / "x.mcap", 1, fault="imu")
    assert run_logged("twip", 1.0, tmp_path / "y.mcap", 1)["twip_state"]["t"].size > 50


def test_a_fault_is_checked_as_the_other_options_are():
    for url, words in (("sim:motor-rig?fault=imu", "fault=imu: the motor rig carries no IMU"),
                       ("sim:twip?fault=wheel", "fault=wheel: a dead sensor: imu, encoder, current")):
        res = run_twr("info", url)
        assert res.returncode == 2 and words in res.stderr, res.stderr
