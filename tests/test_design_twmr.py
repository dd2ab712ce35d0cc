"""Issue #24 part 2: `twr design twmr`, Chapter 4's tracking SMC with the thesis's conditions
checked along the reference, simulated on the kinematic model and uploaded."""

import json
import math

import pytest
from conftest import run_twr


def test_the_lemniscate_design_names_where_condition_4_37_fails(tmp_path):
    out = tmp_path / "lem"
    r = run_twr("design", "twmr", "--trajectory", "lemniscate", "--out", out)
    # with perfect actuators the law tracks by commanding 3.18 m/s; held to --v-max 0.5 it
    # does not (2.7 cm from 8 s), and the verdict is the limited one
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "held to --v-max 0.5 m/s" in err[0] and "does not track" in err[0], err
    assert "commands up to 3.18 m/s" in err[0] and not (out / "gains.json").exists()
    d = json.loads((out / "design.json").read_text())
    sim = d["simulation"]
    assert sim["peak_v"] <= 0.5 + 1e-12 and sim["peak_w"] <= 1.0 + 1e-12
    assert sim["unlimited_peak_v"] == pytest.approx(3.178, abs=0.01) and sim["max_error_after_8s_m"] > 0.02
    assert d["verdict"] == "does not track"
    windows = d["condition_4_37"]["windows"]
    # v_d of (4.57) is least at the figure of eight's four ends, where 0.1·sin²θ_e = v_d
    assert len(windows) == 4
    for w in windows:
        v = 0.6 * math.sqrt(0.04 * math.cos(0.2 * w["at_s"]) ** 2 + 0.01 * math.cos(0.1 * w["at_s"]) ** 2)
        assert w["v_d"] == pytest.approx(v, rel=1e-6)
        assert w["theta_e_max_deg"] == pytest.approx(math.degrees(math.asin(math.sqrt(v / 0.1))), abs=1e-6)
        assert abs(abs(w["x_d"]) - 0.599) < 0.005 and abs(abs(w["y_d"]) - 0.437) < 0.005
    assert d["assumption_4_2"]["holds"] and d["assumption_4_2"]["v_d_max"] == pytest.approx(0.1342, abs=1e-4)
    assert d["time_constant_s"]["min"] == pytest.approx(0.7 / 0.13416, rel=1e-3)
    md = (out / "report.md").read_text()
    assert "(4.37)" in md and "Remark 4.4" in md and "(4.45)" in md and "Remark 4.9" in md and "| 23.25 s |" in md
    assert (out / "tracking.png").stat().st_size > 10000


def test_the_circle_design_uploads_and_tracks(tmp_path):
    out = tmp_path / "circle"
    r = run_twr("design", "twmr", "--out", out, "--upload", "sim:twmr?trajectory=circle&fast=1")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith("tracks: max error ")
    d = json.loads((out / "design.json").read_text())
    assert d["time_constant_s"]["min"] == pytest.approx(3.5) and d["factors_4_9"]["largest"] == pytest.approx(1.0)
    assert d["condition_4_37"]["windows"] == [] and d["domain_pi"]["holds"]
    g = json.loads((out / "gains.json").read_text())
    assert (g["controller"], g["k1"], g["k2"], g["rho"], g["delta"]) == ("twmr_smc", 7, 10, 4, 0.6)
    up = json.loads((out / "upload.json").read_text())
    assert up["ack"]["status"] == "ok" and up["ok"] and up["figure"] < 0.02


def test_gains_that_break_remark_4_4_are_refused_in_one_line(tmp_path):
    r = run_twr("design", "twmr", "--k1", "3", "--out", tmp_path / "o")
    assert r.returncode == 2 and "Remark 4.4" in r.stderr and "K1 ≥ 0.5·K2" in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and not (tmp_path / "o").exists()
