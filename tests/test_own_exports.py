"""twr reads its own CSV export (#29 item 14): `twr export`'s imu_raw.csv and
motor_sample.csv go into `calibrate imu`, `fuse` and `identify motor` and give what the
log itself gives; a refused header is shown whole."""

import json

import numpy as np
import pytest

from conftest import run_twr


def _ok(res):
    assert res.returncode == 0, res.stderr
    return res


@pytest.mark.xdist_group("imu")  # the session is cached on the worker test_calibrate's run on
def test_calibrate_imu_reads_an_export_csv_as_the_counts_it_holds(tmp_path):
    from imu_sessions import session

    from twr.calibrate import inputs

    t, acc, gyr, model = session(3)
    header = "host_time_s,device_time_s,publish_time_s,seq,gx,gy,gz,ax,ay,az,gyro_fs_dps,accel_fs_g\n"
    rows = [f"{1.8e9 + ti:.9f},{ti:.6f},{1.8e9 + ti:.9f},{k},{g[0]:.0f},{g[1]:.0f},{g[2]:.0f},"
            f"{a[0]:.0f},{a[1]:.0f},{a[2]:.0f},{model.gyro_fs_dps},{model.accel_fs_g}\n"
            for k, (ti, a, g) in enumerate(zip(t, acc, gyr))]
    export = tmp_path / "twip_imu_raw.csv"
    export.write_text(header + "".join(rows))
    plain = tmp_path / "plain.csv"
    plain.write_text("t,ax,ay,az,gx,gy,gz\n" + "".join(
        f"{ti:.6f},{a[0]:.0f},{a[1]:.0f},{a[2]:.0f},{g[0]:.0f},{g[1]:.0f},{g[2]:.0f}\n"
        for ti, a, g in zip(t, acc, gyr)))
    # the export's rows read as the same samples as the counts with their ranges named
    a = inputs.read(export)
    b = inputs.read(plain, inputs.CsvUnits("counts", "counts", model.accel_fs_g, model.gyro_fs_dps))
    assert np.array_equal(a.acc, b.acc) and np.array_equal(a.gyr, b.gyr) and np.allclose(a.t, b.t, atol=1e-9)
    # and the command takes it: the fitted gyro scales are the sensor's true ones
    _ok(run_twr("calibrate", "imu", export, "--out", tmp_path / "a.json"))
    from twr.models.imu import gyro_si_per_count

    fitted = json.loads((tmp_path / "a.json").read_text())["gyro"]["scale"]
    true = np.array(model.gyro.scale) / gyro_si_per_count(model.gyro_fs_dps)  # per nominal rad/s
    assert np.allclose(fitted, true, rtol=1e-3), (fitted, true)


def test_fuse_and_identify_read_the_csvs_twr_export_writes(tmp_path):
    _ok(run_twr("log", "sim:twip?fast=1", "--out", tmp_path / "twip.mcap", "--duration", "1", "--quiet"))
    _ok(run_twr("export", tmp_path / "twip.mcap", "--csv", tmp_path / "csv"))
    _ok(run_twr("fuse", tmp_path / "csv" / "twip_imu_raw.csv", "--out", tmp_path / "a.csv"))
    _ok(run_twr("fuse", tmp_path / "twip.mcap", "--out", tmp_path / "b.csv"))
    a, b = (np.loadtxt(tmp_path / f"{n}.csv", delimiter=",", skiprows=1) for n in "ab")
    # the same attitudes: the CSV's device time is the log's to the µs, as the export prints it
    assert a.shape == b.shape and np.allclose(a, b, rtol=0, atol=1e-6), np.abs(a - b).max()

    _ok(run_twr("identify", "run", "sim:motor-rig?fast=1", "--protocol", "quick", "--out", tmp_path / "rig"))
    _ok(run_twr("export", tmp_path / "rig" / "run.mcap", "--csv", tmp_path / "rigcsv", "--topics", "motor_sample"))
    (csv,) = (tmp_path / "rigcsv").glob("*motor_sample.csv")
    _ok(run_twr("identify", "motor", csv, "--out", tmp_path / "fromcsv"))
    _ok(run_twr("identify", "motor", tmp_path / "rig" / "run.mcap", "--out", tmp_path / "frommcap"))
    p, q = (json.loads((tmp_path / n / "params.json").read_text()) for n in ("fromcsv", "frommcap"))
    for name in ("K_T", "K_E", "B_M", "J_M"):
        # the CSV holds the device time to the µs and the fields as logged
        assert np.isclose(p[name]["value"], q[name]["value"], rtol=1e-6), (name, p[name], q[name])


def test_a_refused_csv_header_is_shown_whole(tmp_path):
    bad = tmp_path / "x.csv"
    cols = "host_time_s,device_time_s,publish_time_s,seq,gx,gy,gz,temperature"
    bad.write_text(cols + "\n" + "1,2,3,4,5,6,7,8\n" * 10)
    for argv in (["calibrate", "imu", bad, "--out", tmp_path / "c.json"], ["fuse", bad, "--out", tmp_path / "a.csv"],
                 ["identify", "motor", bad, "--out", tmp_path / "r"]):
        res = run_twr(*argv)
        assert res.returncode == 2 and cols in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
