"""`twr reproduce thesis`: the thesis's experiments on the virtual robots, one report."""

import csv
import html as html_lib
import json
import math
import re
import signal
import subprocess
import sys

import pytest
from conftest import run_twr
from twr.link.mcaplog import read_records


def test_reproduce_thesis_quick_writes_every_experiment_beside_the_thesis(tmp_path):
    out = tmp_path / "thesis"
    r = run_twr("reproduce", "thesis", "--out", out, "--quick", timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"{out / 'report.html'}: 5 experiments")
    numbers = json.loads((out / "reproduce.json").read_text())
    exps = numbers["experiments"]
    assert set(exps) == {"twmr-line", "twmr-circle", "twmr-lemniscate", "twip-balance", "twip-slope"}
    # the numbers against the devices' own ground truth and the thesis
    assert abs(exps["twip-slope"]["final_x2_rad"] - 0.1368) < 0.01              # (6.9)
    assert exps["twip-balance"]["peak_pitch_after_3s_rad"] < 0.05                # Section 5.5
    assert exps["twip-balance"]["peak_pitch_rad"] > 0.43                         # from 0.4363
    for traj in ("circle", "lemniscate"):                                       # SMC settles first
        e = exps[f"twmr-{traj}"]
        assert e["smc"]["settling_s"] is not None, (traj, e)
        assert e["pid"]["settling_s"] is None or e["smc"]["settling_s"] < e["pid"]["settling_s"], (traj, e)
    # beside each firmware run, the thesis's own simulation (Figs 4.6, 4.12, 4.18, 5.6, 6.3)
    for traj in ("line", "circle", "lemniscate"):
        sim = exps[f"twmr-{traj}"]["simulation"]
        assert sim["smc"]["settling_s"] is not None and sim["smc"]["final_error_m"] < 0.02, (traj, sim)
    for name, e in exps["twip-balance"]["equations_5_34"].items():
        assert e["peak_error_after_3s_rad"] < 0.005, (name, e)               # the linear model settles
    eq6 = exps["twip-slope"]["equations_6_1"]
    assert abs(eq6["nominal"]["final_pitch_rad"] - 0.1368) < 1e-3
    # with the thesis's own τ_W = 0.1·x2 + 0.2·sgn(y2) it rests where n3·sin x2 = c5 + τ_W, x2 < 0
    from twr.models.pendulum import TABLE_6_1
    from scipy.optimize import brentq

    n3, alpha = TABLE_6_1.n[2], math.radians(5)
    c5 = 2 * TABLE_6_1.gravity_mps2 * TABLE_6_1.R * (TABLE_6_1.M_B + TABLE_6_1.M_W) * math.sin(alpha)
    rest = brentq(lambda x: n3 * math.sin(x) - c5 - 0.1 * x + 0.2, -0.5, 0.0)
    assert eq6["thesis's τ_M, τ_W"]["final_pitch_rad"] == pytest.approx(rest, abs=1e-3)
    assert any("thesis's own equations with its τ_M" in d for d in numbers["disagreements"])
    html = (out / "report.html").read_text()
    for figs in ("4.6-4.11", "4.12-4.17", "4.18-4.23", "5.6-5.11", "6.3-6.5"):
        assert f"Figs {figs}" in html
    assert html.count("data:image/png;base64,") == 15 and "src=\"twmr" not in html  # self-contained
    text = html_lib.unescape(re.sub(r"<[^>]+>", "", html))
    for line in numbers["disagreements"]:                                       # each one stated
        assert line in text
    # every run's log is a finished MCAP with the device's channels
    for name in ("twmr-line-smc", "twmr-circle-pid", "twip-balance", "twip-slope-sofc"):
        topics = {item[1].topic for item in read_records(out / f"{name}.mcap") if isinstance(item, tuple)}
        assert ("/twmr/twmr_pose" if name.startswith("twmr") else "/twip/twip_state") in topics
    rows = list(csv.DictReader((out / "twip-slope-sofc.csv").open()))
    assert float(rows[0]["y2"]) > 0.3 and abs(float(rows[-1]["y2"]) - 0.1368) < 0.01
    # the lemniscate is (4.52): a whole figure of eight in the full run, the printed start named
    assert any("1.3963 rad (80°)" in d and "26.6°" in d for d in numbers["disagreements"])
    # an existing folder is refused before any work, as every command that writes does
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"\xff\xd8")
    r = run_twr("reproduce", "thesis", "--out", other, "--quick")
    assert r.returncode == 2 and "add --force to replace it" in r.stderr and r.stderr.count("\n") == 1
    assert sorted(p.name for p in other.iterdir()) == ["cat.jpg"]


def test_reproduce_stopped_by_sigterm_leaves_the_old_report_whole(tmp_path):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "reproduce.json").write_text("{}")  # an earlier reproduction
    p = subprocess.Popen([sys.executable, "-m", "twr", "reproduce", "thesis", "--out", str(out),
                          "--force"],
                         stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    assert "twr reproduce: twmr line, SMC" in p.stderr.readline()  # under way
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=10) == 130 and "interrupted" in p.stderr.read()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["thesis"]  # no half-built folder
    assert [x.name for x in out.iterdir()] == ["reproduce.json"]
