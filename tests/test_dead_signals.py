"""A dead sensor gets no verdict (#29 item 5, #31): the firmware checks its MPU9250 (at its
start and as it reads) and reports its fault state, which the tools that judge a robot say
instead of a verdict; they also check that the signals under the verdict are alive (the
encoders and currents answering the duty, which the firmware cannot judge) and say which
one is dead.  The virtual robots' `fault=` makes the part fail as a real one does."""


import pytest

from conftest import run_twr


def _no_verdict(res, *words):
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert all(w in err[-1] for w in words), err[-1]
    assert "balanced" not in res.stdout and "tracks" not in res.stdout


def test_design_upload_refuses_a_robot_whose_imu_is_not_found(tmp_path, thesis_gains):
    # an MPU9250 that does not answer: the firmware's start finds no part and stays in its
    # fault state, which the tool reports instead of judging the gains
    gains = thesis_gains
    res = run_twr("design", "upload", gains, "sim:twip?hold=1&fast=1&fault=imu", "--log", tmp_path / "u.mcap")
    _no_verdict(res, "the device reports a fault: IMU not found (WHO_AM_I 0x00)", "no verdict")
    res = run_twr("design", "upload", gains, "sim:twip?hold=1&fast=1", "--log", tmp_path / "ok.mcap")
    assert res.returncode == 0, res.stderr
    line = res.stdout.strip().splitlines()[-1]
    assert line.startswith("balanced:") and "judged on twip_state.x3" in line and "accelerometer (mean |a|" in line


def test_calibrate_live_takes_no_pose_from_a_stuck_imu(tmp_path):
    # the reading freezes 1 s after power-up: the firmware sees it stand still for 50 ms
    res = run_twr("calibrate", "live", "sim:twip?fast=1&fault=imu-stuck", "--out", tmp_path / "c.json",
                  timeout=120)
    _no_verdict(res, "the device reports a fault: IMU reading stuck (the same counts for 50 ms)")
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("fault, words", [("encoder", "the encoder's count did not change"),
                                          ("current", "the current sensor read at most 0.0 mA")])
def test_identify_run_stops_on_a_dead_rig_sensor(tmp_path, fault, words):
    res = run_twr("identify", "run", f"sim:motor-rig?fast=1&fault={fault}", "--protocol", "quick",
                  "--out", tmp_path / "r")
    _no_verdict(res, "a signal it fits is dead", words, "while its motor was driven")
    assert not (tmp_path / "r" / "params.json").exists()


def test_reproduce_refuses_numbers_from_a_faulted_robot(tmp_path):
    from twr.common.errors import UserError
    from twr.reproduce.run import run_logged

    with pytest.raises(UserError, match=r"the virtual twip: the device reports a fault: IMU configuration lost "
                                        r"\(register 0x6A reads 0x00, written 0x10\)"):
        run_logged("twip", 1.0, tmp_path / "x.mcap", 1, fault="imu-writes")
    assert run_logged("twip", 1.0, tmp_path / "y.mcap", 1)["twip_state"]["t"].size > 50


def test_a_fault_is_checked_as_the_other_options_are():
    for url, words in (("sim:motor-rig?fault=imu", "fault=imu: the motor rig runs without an IMU"),
                       ("sim:twip?fault=wheel", "fault=wheel: a dead sensor or a board's fault: imu, encoder, "
                                                "current, imu-id")):
        res = run_twr("info", url)
        assert res.returncode == 2 and words in res.stderr, res.stderr
