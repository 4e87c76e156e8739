"""The bike filter inside the balancing loop, and its rest detector: a balanced bike drifts so slowly
that the generic rest test (rate and jolt small) takes the drift for gyro bias; the bike filter also
asks the accelerometer whether gravity stays put."""

import math

import numpy as np
import pytest

from sbmb.sim.synthetic_imu import ACC_NOISE_DENSITY, GYRO_BIAS, GYRO_NOISE_DENSITY
from sbmb.fusion.registry import make_estimator
from sbmb.params import load_params
from sbmb.sim.scenario import Scenario, simulate

RATE_HZ = 100.0
G = 9.81


def lean_error_rms_deg(result):
    """RMS of estimated minus true lean [deg] after the release."""
    rows = zip(result.recorder.column("t_s"), result.recorder.column("lean_deg"),
               result.recorder.column("true_lean_deg"))
    errors = [est - true for t, est, true in rows if t > 0.0]
    return math.sqrt(sum(e * e for e in errors) / len(errors))


def test_bike_filter_keeps_the_simulated_bike_up():
    """30 s: long enough for the bike filter's 10 s rest window to pass while balanced. Bound 0.05 deg:
    the generic ahrs9 keeps 0.02-0.06 deg in this loop (seeds 0-4) and the bike filter 0.012-0.025;
    taking the drift for bias made it 0.77 deg and the bike fell over."""
    result = simulate(load_params(), Scenario(estimator="bike", duration_s=30.0, push_torque_n_m=0.05))
    assert result.metrics["recovered"], result.metrics["stop_reason"]
    assert lean_error_rms_deg(result) < 0.05


def _still_lean_stream(seconds, lean_rate_rad_s, seed):
    """(gyr, acc) at 100 Hz of a frame leaning about body x from 3 deg at a constant rate, with the
    MPU-9250's noise and the synthetic sets' gyro bias."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE_HZ)
    lean = math.radians(3.0) + lean_rate_rad_s * np.arange(n) / RATE_HZ
    gyr = np.zeros((n, 3)) + GYRO_BIAS
    gyr[:, 0] += lean_rate_rad_s
    gyr += rng.normal(scale=GYRO_NOISE_DENSITY * math.sqrt(RATE_HZ / 2), size=(n, 3))
    acc = np.stack([0.0 * lean, -G * np.sin(lean), -G * np.cos(lean)], -1)
    acc += rng.normal(scale=ACC_NOISE_DENSITY * math.sqrt(RATE_HZ / 2), size=(n, 3))
    return gyr.tolist(), acc.tolist()


def _run(gyr, acc, **settings):
    est = make_estimator("bike", use_mag=False, **settings)
    flags = []
    for g, a in zip(gyr, acc):
        est.update(tuple(g), tuple(a), None, 1.0 / RATE_HZ)
        flags.append(est.at_rest)
    return est, np.array(flags)


@pytest.mark.parametrize("rate_deg_s", [0.02, 0.2])
def test_a_slow_lean_drift_is_not_rest(rate_deg_s):
    """0.02 deg/s: the accelerometer's low-pass turns 0.2 deg in the 10 s window, past rest_tilt
    (0.086 deg); the generic test (below 2 deg/s, no jolt) calls it rest."""
    gyr, acc = _still_lean_stream(40.0, math.radians(rate_deg_s), seed=3)
    _, flags = _run(gyr, acc)
    assert not flags.any()


@pytest.mark.parametrize("seed", [1, 2])
def test_a_parked_bike_is_at_rest_and_learns_its_yaw_bias(seed):
    """6D: the yaw bias is seen by nothing but the rest test. 0.05 deg/s: the bound of the other
    filters' rest-bias tests (tests/fusion/test_fusion_accuracy.py)."""
    gyr, acc = _still_lean_stream(60.0, 0.0, seed=seed)
    est, flags = _run(gyr, acc)
    assert flags[3000:].mean() > 0.5
    assert abs(est.gyro_bias[2] - GYRO_BIAS[2]) < math.radians(0.05)
