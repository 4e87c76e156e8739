"""Collectors: poses are found and de-duplicated, feedback says what is missing, running out of time says
so."""

import pytest

from sbmb.calibration.collect import AccelCollector, GyroCollector, MagCollector, collect
from sbmb.sim.calibration_motion import scripted_imu
from sbmb.core.messages import ImuSample
from sbmb.errors import UserError
from sbmb.params import load_params

RATE_HZ = 100.0


def still(collector, t0, seconds, acc, gyr=(0.001, 0.0, 0.0)):
    for k in range(int(seconds * RATE_HZ)):
        collector.add(ImuSample(t0 + k / RATE_HZ, gyr, acc))
    return t0 + seconds


def test_poses_are_captured_once_and_repeats_are_not_new():
    c = AccelCollector(poses=3)
    t = still(c, 0.0, 0.5, (0.0, 0.0, -9.81))
    assert c.advice() == "hold still" and c.detector.poses == []
    t = still(c, t, 1.0, (0.0, 0.0, -9.81))
    assert len(c.detector.poses) == 1
    c.add(ImuSample(t, (1.0, 0.0, 0.0), (0.0, 0.0, -9.81)))                  # turning
    t = still(c, t + 0.01, 1.5, (0.0, 0.5, -9.8))                            # 3 deg away: the same pose
    assert len(c.detector.poses) == 1 and c.advice() == "seen this orientation already: turn to a new one"
    c.add(ImuSample(t, (1.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
    still(c, t + 0.01, 1.5, (0.0, -9.81, 0.0))
    assert len(c.detector.poses) == 2 and c.progress() == pytest.approx(2 / 3)
    c.add(ImuSample(t + 2.0, (1.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
    assert c.advice() == "turn to a new orientation and hold still (rotate about Y (+X up))"


def test_a_shaking_pose_is_not_a_pose():
    c = AccelCollector()
    for k in range(300):
        c.add(ImuSample(k / RATE_HZ, (0.0, 0.0, 0.0), (0.0, 0.5 * (-1) ** k, -9.81)))  # vibrating
    assert c.detector.poses == []


def test_gyro_record_starts_when_the_sensor_is_set_down():
    c = GyroCollector(duration_s=1.0)
    for k in range(50):
        c.add(ImuSample(k / RATE_HZ, (0.0, 0.5, 0.0), (0.0, 0.0, -9.81)))
    assert c.t == [] and c.advice() == "set the sensor down and hold still"
    still(c, 0.5, 1.2, (0.0, 0.0, -9.81))
    assert c.done() and c.t[0] == 0.5


def test_running_out_of_time_says_what_is_missing():
    imu, clock, rate_hz, duration_s = scripted_imu(load_params(), "gyro")  # it only ever stands still
    with pytest.raises(UserError, match=r"not enough calibration data after 5 s \(\d+% done\): rotate about"):
        collect(imu, clock, MagCollector(), rate_hz, 5.0)
