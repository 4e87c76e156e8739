"""Gyro bias: a still record gives the bias; a moved one is refused with how much it moved."""

import numpy as np
import pytest

from sbmb.calibration.gyro_bias import estimate_gyro_bias
from sbmb.errors import UserError

RATE_HZ = 100.0
BIAS = np.array([0.0175, -0.0087, 0.0052])  # rad/s (1, -0.5, 0.3 deg/s)
NOISE = 0.0012                              # rad/s per sample


def still_record(seconds=5.0, seed=0):
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    gyr = BIAS + rng.normal(scale=NOISE, size=(n, 3))
    acc = np.array([0.0, 0.0, -9.81]) + rng.normal(scale=0.02, size=(n, 3))
    return t, gyr, acc


def test_bias_is_the_average_within_its_uncertainty():
    t, gyr, acc = still_record()
    result = estimate_gyro_bias(t, gyr, acc)
    sigma = NOISE / np.sqrt(len(t))
    assert np.abs(result.bias - BIAS).max() < 5 * sigma
    assert result.quality["bias_uncertainty_rad_s"] == pytest.approx([sigma] * 3, rel=0.15)
    assert result.quality["turned_deg"] < 0.1 and result.quality["tilted_deg"] < 0.1


def test_turned_sensor_is_refused_with_the_angle():
    t, gyr, acc = still_record()
    # a 0.5 s turn at 60 deg/s about Z: 30 deg, invisible to the accelerometer
    gyr[200:250, 2] += np.radians(60.0)
    with pytest.raises(UserError,
                       match=r"moved while the gyro bias was measured: it turned (2[0-9]|30)\.\d\d deg"):
        estimate_gyro_bias(t, gyr, acc)


def test_tilted_sensor_is_refused_with_the_tilt():
    t, gyr, acc = still_record()
    tilt = np.radians(5.0)
    acc[250:] = np.array([0.0, -9.81 * np.sin(tilt), -9.81 * np.cos(tilt)])  # set down again, 5 deg over
    with pytest.raises(UserError, match=r"tilted [2-5]\.\d\d deg \(limit 1\)"):
        estimate_gyro_bias(t, gyr, acc)


def test_too_short():
    t, gyr, acc = still_record(seconds=0.5)
    with pytest.raises(UserError,
                       match=r"only 50 gyro samples over 0\.49 s; hold the sensor still for at least 1 s"):
        estimate_gyro_bias(t, gyr, acc)


def test_saturated_gyro():
    t, gyr, acc = still_record()
    gyr[10, 0] = np.radians(250.0)
    with pytest.raises(UserError, match="1 gyro samples are saturated"):
        estimate_gyro_bias(t, gyr, acc)


def test_time_must_increase():
    t, gyr, acc = still_record()
    t[100] = t[99]
    with pytest.raises(UserError, match="time stamps must increase"):
        estimate_gyro_bias(t, gyr, acc)
