"""Mahony fusion, the biquad and the Allan deviation, against references and real data."""

import math

import numpy as np
import pytest
import twr.calibrate.mahony as mahony_mod
from conftest import BROAD, needs_broad, run_twr
from twr.calibrate import Mahony, allan, biquad, broad


def _motion(n=4000, fs=200.0, seed=0):
    """Rotating sensor with gravity, a gyro bias, noise and bumps: (gyr, acc)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    gyr = np.column_stack([0.8 * np.sin(0.7 * t), 0.5 * np.cos(1.1 * t), 0.3 * np.sin(0.3 * t)])
    acc = np.tile([0.3, -0.4, 9.7], (n, 1)) + rng.normal(0, 0.05, (n, 3))
    acc[::300] += 5.0  # bumps
    return gyr + 0.01 + rng.normal(0, 0.002, (n, 3)), acc


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_batch_and_streaming_faces_give_identical_numbers(monkeypatch, backend):
    if backend == "python":
        monkeypatch.setattr(mahony_mod, "_run", mahony_mod._run_python)
    elif mahony_mod.BACKEND != "numba":
        pytest.skip("numba not installed")
    gyr, acc = _motion()
    for make in (lambda: Mahony(sample_rate=200.0), lambda: Mahony(2.0, 0.05, 200.0, reject_mps2=2.0)):
        batch = make().run(gyr, acc)
        f = make()
        stream = np.array([f.update(g, a) for g, a in zip(gyr, acc)])
        assert np.abs(batch - stream).max() <= 1e-12


def test_run_continues_from_the_state_update_left():
    gyr, acc = _motion()
    a = Mahony(sample_rate=200.0)
    first = a.run(gyr[:1000], acc[:1000])
    rest = a.run(gyr[1000:], acc[1000:])
    whole = Mahony(sample_rate=200.0).run(gyr, acc)
    assert np.abs(np.vstack([first, rest]) - whole).max() <= 1e-12


def test_rest_detection_learns_the_gyro_bias_and_tilt_converges_from_the_first_sample():
    fs, n = 100.0, 3000
    rng = np.random.default_rng(1)
    roll, pitch = math.radians(20), math.radians(-35)
    g = 9.80665 * np.array([-math.sin(pitch), math.sin(roll) * math.cos(pitch),
                            math.cos(roll) * math.cos(pitch)])
    acc = g + rng.normal(0, 0.03, (n, 3))
    bias = np.array([0.02, -0.015, 0.01])
    gyr = bias + rng.normal(0, 0.002, (n, 3))
    f = Mahony(sample_rate=fs)
    q = f.run(gyr, acc)
    e = mahony_mod.euler(q)
    assert abs(e[0, 0] - roll) < 0.02 and abs(e[0, 1] - pitch) < 0.02  # from the first sample
    assert np.abs(e[-1, :2] - [roll, pitch]).max() < math.radians(0.2)
    assert np.abs(f.bias - bias).max() < 1e-3
    plain = Mahony.plain(0.15, 0.0, fs)  # no integral, no rest detection: the bias stays
    plain.run(gyr, acc)
    assert np.abs(plain.bias).max() == 0.0


@needs_broad
def test_plain_filter_agrees_with_ahrs_mahony_on_a_broad_trial():
    ahrs = pytest.importorskip("ahrs")
    trial = broad.load(broad.trials(BROAD)[0])
    n = 20000
    ours = Mahony.plain(0.74, 0.0012, trial.sample_rate)
    q = ours.run(trial.gyr[:n], trial.acc[:n])
    theirs = ahrs.filters.Mahony(gyr=trial.gyr[:n], acc=trial.acc[:n], frequency=trial.sample_rate,
                                 k_P=0.74, k_I=0.0012, q0=q[0]).Q
    d = np.clip(np.abs((q[1:] * theirs[1:]).sum(axis=1)), 0, 1)
    rms = np.degrees(np.sqrt(np.mean((2 * np.arccos(d)) ** 2)))
    assert rms < 0.05


@needs_broad
def test_default_settings_reach_under_2_5_degrees_on_the_broad_trials():
    errs = []
    for p in broad.trials(BROAD):
        t = broad.load(p)
        errs.append(broad.inclination_rmse_deg(Mahony(sample_rate=t.sample_rate).run(t.gyr, t.acc), t))
    assert len(errs) == 16 and np.mean(errs) < 2.5


@needs_broad
def test_twr_fuse_on_a_broad_trial_writes_attitude(tmp_path):
    path = broad.trials(BROAD)[2]
    r = run_twr("fuse", path, "--out", tmp_path / "att.csv")
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "att.csv").read_text().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,roll,pitch,yaw"
    q = np.loadtxt(tmp_path / "att.csv", delimiter=",", skiprows=1)
    assert broad.inclination_rmse_deg(q[:, 1:5], broad.load(path)) < 2.5


def test_biquad_chunked_equals_one_shot_and_reports_its_delay():
    d = biquad.design(20.0, 1000.0)
    x = np.random.default_rng(2).normal(size=(5000, 3))
    whole = biquad.Biquad(d)(x)
    f = biquad.Biquad(d)
    parts = np.vstack([f(x[i:i + 137]) for i in range(0, len(x), 137)])
    assert np.abs(parts - whole).max() < 1e-12
    # a 2nd-order Butterworth delays low frequencies by √2 / (2π fc)
    assert abs(d.group_delay_s() - math.sqrt(2) / (2 * math.pi * 20.0)) < 2e-4
    c = d.coefficients
    assert abs((c["b0"] + c["b1"] + c["b2"]) / (1 + c["a1"] + c["a2"]) - 1) < 1e-12  # unit DC gain
    with pytest.raises(ValueError, match="Nyquist"):
        biquad.design(600.0, 1000.0)


def test_allan_deviation_reads_the_white_noise_density():
    fs, density = 200.0, 0.004  # rad/s/√Hz
    x = np.random.default_rng(3).normal(0, density * math.sqrt(fs), (200_000, 3))
    p = allan.noise_parameters(x, fs)
    assert np.allclose(p["random_walk"], density, rtol=0.05)
    taus, sig = allan.allan_deviation(x[:, 0], fs)
    k = np.searchsorted(taus, 10.0)
    assert abs(sig[k, 0] * math.sqrt(taus[k]) / density - 1) < 0.1  # −½ slope
